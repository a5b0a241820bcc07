<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the lipschitz_ctl node executables under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  (selected by lipschitz_ctl/nodes/dds_transport.py, which then sets the range to SYSTEM_DEFAULT so
  that rmw_fastrtps keeps these transports): UDPv4 on the loopback interface only, no shared memory,
  127.0.0.1 as initial discovery peer (what rmw_fastrtps itself configures for LOCALHOST, minus SHM).
  Why no SHM: a SIGKILLed peer can leave an SHM port's interprocess mutex locked and stall every
  publisher to that port for ~2 s (docs/decisions.md, benchmarks/dds_transport.py).
  Use your own profile with FASTRTPS_DEFAULT_PROFILES_FILE, or Fast DDS's defaults with
  LIPSCHITZ_CTL_DDS_TRANSPORT=fastdds.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>lipschitz_ctl_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- participants per host reachable through the initial peer (rmw_fastrtps uses 32) -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="lipschitz_ctl_localhost_udp" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>lipschitz_ctl_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <!-- A participant that dies without saying goodbye (SIGKILL) leaves the graph after its lease:
               2 s instead of Fast DDS's 20 s, so a restarted controller is not refused (the plant refuses
               commands while /joint_commands has more publishers than expected) for 20 s. -->
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
              <nanosec>0</nanosec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
