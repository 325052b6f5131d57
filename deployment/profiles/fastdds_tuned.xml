<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS for a real vehicle or lab network: shared memory (32 MiB segment) between processes on
     one computer, UDPv4 on all interfaces with 4 MiB socket buffers. Vendor defaults (512 KiB segment,
     ~212 KB kernel buffers) are 10-100x slower for MiB-sized images. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sm_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>sm_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="spacemind" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>sm_shm</transport_id>
          <transport_id>sm_udp</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
