<?xml version="1.0" encoding="UTF-8"?>
<!-- Test deployment: one watched camera that may be restarted, and health. -->
<deployment name="health_restart" domain="1" transport="loopback">
  <process name="sensors" restart="on-failure" max-restarts="3">
    <component name="camera" type="demo.FramePublisher">
      <param name="rate_hz" value="2"/>
      <param name="width" value="16"/>
      <param name="height" value="16"/>
    </component>
  </process>
  <process name="health" restart="on-failure" max-restarts="3">
    <component name="health" type="health.Monitor">
      <param name="watch" value="camera"/>
    </component>
  </process>
</deployment>
