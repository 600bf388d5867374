<?xml version="1.0" encoding="UTF-8" ?>
<!-- The Fast DDS profile of the ROS 2 driver's participant (tests/robot/ros_driver.py), the
     stand-in camera: one raw frame of the synthetic camera (640 x 480 bgr8: 921,600 bytes) is
     one shared-memory message. With Fast DDS's defaults (65,500-byte messages in a 512 KiB
     segment) a frame is 15 fragments that overwrite each other in the segment before the node's
     best-effort (sensor-data) reader has taken them; a frame missing one fragment is lost, and
     on a loaded machine nearly every frame is (gaps of several seconds between two delivered
     frames, longer than the node's 30 s wait for a frame in a CI run). The node itself keeps
     Fast DDS's defaults, as beside a real camera. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>frames</transport_id>
        <type>SHM</type>
        <!-- a frame and its header in one message; eight of them in the segment -->
        <maxMessageSize>2097152</maxMessageSize>
        <segment_size>16777216</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="driver" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>frames</transport_id>
          <transport_id>udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
