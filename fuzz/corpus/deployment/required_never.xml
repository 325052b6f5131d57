<?xml version="1.0" encoding="UTF-8"?>
<!-- Test deployment: a required process that must not be restarted. -->
<deployment name="required_never" domain="1" transport="loopback">
  <process name="sensors" restart="never" required="true">
    <component name="camera" type="demo.FramePublisher">
      <param name="rate_hz" value="2"/>
      <param name="width" value="16"/>
      <param name="height" value="16"/>
    </component>
  </process>
  <process name="spare" restart="never" required="false">
    <component name="counter" type="demo.FrameCounter"/>
  </process>
</deployment>
