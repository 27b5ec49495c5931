<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for full-size camera images on one computer (camera driver and vinenav
  on the same robot PC, as on the paper's Jackal).

  Fast DDS's default shared-memory segment (512 KB) is smaller than a 640 x 480 rgb8 frame
  (900 KB), so such frames go over UDP, where best-effort (sensor-data QoS) fragments are lost
  once the socket buffer fills: at 30 Hz about 80 % of the frames never arrive. A 16 MB
  segment carries them in shared memory. UDP stays for discovery, on loopback only.

  Use it in every process of the graph (driver and vinenav alike):
    export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/vinenav/ros/params/fastdds_large_images.xml
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>vinenav_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>vinenav_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="vinenav_large_images" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>vinenav_shm</transport_id>
        <transport_id>vinenav_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
