<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of stmot_ros.
  * Participant: a 64 MB shared-memory segment, so that camera images (0.9 MB for 640x480 bgr8, 6.2 MB for
    1920x1080) pass through shared memory without waiting for the default 512 KB segment to drain. UDPv4 stays
    for discovery and for other hosts.
  * Data writers: a reliable writer announces what it has sent (heartbeat) every 5 ms instead of every 3 s, so
    that subscribers acknowledge promptly. `stmot replay` at rate 0 and in lockstep waits for these
    acknowledgements (wait_for_all_acked every few messages); with the default period a window of small
    messages can wait up to 3 s. Heartbeats go out only while a writer has unacknowledged messages.

  Used by `stmot replay` when FASTRTPS_DEFAULT_PROFILES_FILE is not set, and by scripts/ros_env.sh:
      export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/stmot_ros/config/fastdds_shm.xml
  It must be set before the process creates its DDS participant (rclpy.init).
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
        <transport_id>stmot_udpv4</transport_id>
        <type>UDPv4</type>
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
    <participant profile_name="stmot_shm_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>stmot_shm</transport_id>
          <transport_id>stmot_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
