<?xml version="1.0" encoding="UTF-8"?>
<!-- Test deployment: a camera whose process hangs before its first heartbeat, every time; health
     reports it never heard after its grace, the launcher restarts it once, then gives up. -->
<deployment name="health_never_heard" domain="1" transport="loopback">
  <process name="sensors" restart="on-failure" max-restarts="1">
    <component name="camera" type="demo.FramePublisher">
      <param name="width" value="16"/>
      <param name="height" value="16"/>
      <param name="start_delay_s" value="3600"/>
    </component>
  </process>
  <process name="health" restart="on-failure" max-restarts="3">
    <component name="health" type="health.Monitor">
      <param name="watch" value="camera"/>
      <param name="startup_grace_s" value="1.5"/>
    </component>
  </process>
</deployment>
