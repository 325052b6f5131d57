<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS (ground side) on a real network: default interface selection, 64 KB messages,
     4 MB socket buffers, large writer-history watermark. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Internal>
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="4MB"/>
      <Watermarks>
        <WhcHigh>64MB</WhcHigh>
      </Watermarks>
    </Internal>
  </Domain>
</CycloneDDS>
