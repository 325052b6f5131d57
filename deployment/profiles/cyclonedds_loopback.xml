<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS (ground side), one machine only: loopback, unicast discovery, 64 KB messages,
     4 MB socket buffers, a large writer-history watermark for image streams towards Fast DDS. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Internal>
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="4MB"/>
      <Watermarks>
        <WhcHigh>64MB</WhcHigh>
      </Watermarks>
    </Internal>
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
