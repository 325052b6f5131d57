<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS, one machine only: shared memory (32 MiB segment, for 1080p frames) between Fast DDS
     processes, UDPv4 on 127.0.0.1 with 4 MiB socket buffers (reaches Cyclone DDS on loopback).
     Used by tests, benchmarks and every deployment with transport="loopback". -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sm_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>sm_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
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
          <!-- A participant that starts later learns of an earlier one only from the earlier one's
               periodic announcement (3 s by default): an observer created before a deployment was
               found by it only ~3 s in, after a short episode's motions (DeltaVFigures failed ~1 in
               10). Announce every 0.5 s; a lost participant is still dropped after 20 s. -->
          <discovery_config>
            <leaseDuration><sec>20</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <!-- Discovery over UDP on 127.0.0.1 only, never over shared memory (port 0: the
               well-known port of the participant id). Fast DDS 2.9's shared-memory listener
               spins forever on a message whose sender's segment is gone (it reads the message
               before it pops it; fixed upstream after 2.9): a tool that exits right after its
               last announcement into the domain's shared discovery port left every slower
               listener of the domain deaf to discovery for good. Shared memory still carries
               the user data. -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address><port>0</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>sm_shm</transport_id>
          <transport_id>sm_udp_loopback</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
