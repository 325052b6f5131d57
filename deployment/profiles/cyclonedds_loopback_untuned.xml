<?xml version="1.0" encoding="UTF-8" ?>
<!-- For benchmark comparison only: loopback like cyclonedds_loopback.xml, vendor default sizes. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <!-- unicast discovery on 127.0.0.1 (lo has no multicast), same port rules as Fast DDS -->
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
