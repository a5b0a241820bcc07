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
      </rtps>
    </participant>
  </profiles>
</dds>
