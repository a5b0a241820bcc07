<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the lipschitz_ctl node executables under ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
  (or SYSTEM_DEFAULT), e.g. across machines: Fast DDS's default UDPv4 transport (multicast discovery on
  every interface) without the shared-memory transport. Selected by lipschitz_ctl/nodes/dds_transport.py;
  see fastdds_localhost_udp.xml and docs/decisions.md for why there is no SHM.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>lipschitz_ctl_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="lipschitz_ctl_udp" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>lipschitz_ctl_udp</transport_id>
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
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
