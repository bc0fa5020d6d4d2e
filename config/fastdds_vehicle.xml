<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of stmot_ros for a vehicle network: config/fastdds_shm.xml (64 MB shared-memory segment,
  5 ms heartbeat) with the UDPv4 transport held to an allowlist of interfaces, so that the node and its peers
  talk over loopback and the vehicle's own network only, never over another interface of the computer (Wi-Fi,
  a service port, a cellular modem).

  Edit the second <address> to the address of this computer on the vehicle network (192.168.10.2 is a
  placeholder); add one <address> per further interface to allow. Fast DDS 2.x (ROS 2 Jazzy) names the
  interfaces by address in <interfaceWhiteList>; an address that is not on this computer is ignored, and
  127.0.0.1 keeps same-host traffic working. Shared memory is local by nature and stays as it is.

  Use it instead of the default profile (before the process starts):
      export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/stmot_ros/config/fastdds_vehicle.xml
  or `ros2 launch stmot_ros stmot.launch.py dds_profile:=fastdds_vehicle.xml`. Together with
  ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE (SUBNET, or LOCALHOST on one computer) this bounds who can
  reach the node; it does not authenticate peers (that is SROS2, see docs/node.md).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>stmot_shm</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>stmot_udpv4_vehicle</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
          <address>192.168.10.2</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <data_writer profile_name="stmot_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>5000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
    <participant profile_name="stmot_vehicle_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>stmot_shm</transport_id>
          <transport_id>stmot_udpv4_vehicle</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
