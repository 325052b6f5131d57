<?xml version="1.0" encoding="UTF-8"?>
<!-- Test deployment: a redis-server whose password comes from an environment variable. -->
<deployment name="redis_password" domain="1" transport="loopback">
  <service name="redis" type="redis-server" password-env="SM_TEST_REDIS_PASSWORD"/>
  <process name="sensors">
    <component name="camera" type="demo.FramePublisher">
      <param name="width" value="16"/>
      <param name="height" value="16"/>
    </component>
  </process>
</deployment>
