<?xml version="1.0" encoding="UTF-8" ?>
<!-- For benchmark comparison only: loopback-restricted like fastdds_loopback.xml, but with the
     vendor's default buffer and segment sizes. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sm_shm_default</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>sm_udp_loopback_default</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- unicast discovery towards participant ids 0..63 on 127.0.0.1 (lo has no multicast) -->
        <maxInitialPeersRange>64</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="spacemind" is_default_profile="true">
      <rtps>
        <builtin>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>sm_shm_default</transport_id>
          <transport_id>sm_udp_loopback_default</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
