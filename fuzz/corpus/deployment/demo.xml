<?xml version="1.0" encoding="UTF-8"?>
<!-- Demo: a synthetic camera in one process, a frame counter in another (mirroring its count into a
     redis-server the launcher starts on a free loopback port), and health watching both. -->
<deployment name="demo" domain="42" transport="loopback">
  <service name="redis" type="redis-server"/>

  <process name="sensors" restart="on-failure" max-restarts="3">
    <component name="camera" type="demo.FramePublisher">
      <param name="rate_hz" value="10"/>
      <param name="width" value="640"/>
      <param name="height" value="480"/>
    </component>
  </process>

  <process name="consumers" restart="on-failure" max-restarts="3">
    <component name="frame_counter" type="demo.FrameCounter">
      <param name="redis_port" value="${redis.port}"/>
    </component>
  </process>

  <process name="health" restart="on-failure" max-restarts="3">
    <component name="health" type="health.Monitor"/>
  </process>
</deployment>
