<?xml version="1.0" encoding="UTF-8"?>
<!-- Test deployment: two hosts (no network needed to be refused or validated). -->
<deployment name="two_hosts" domain="1" transport="tuned" security="none">
  <host name="flight" address="10.77.0.1"/>
  <host name="io" address="10.77.0.2"/>
  <process name="sensors" host="io">
    <component name="camera" type="demo.FramePublisher"/>
  </process>
  <process name="health" host="flight">
    <component name="health" type="health.Monitor"/>
  </process>
</deployment>
