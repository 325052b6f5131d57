<?xml version="1.0" encoding="UTF-8"?>
<!-- The embedded simulator behind the Redis contract: redis-server, sm-sim (Three.js-like capture
     semantics: periodic 2 Hz captures), gateway_redis bridging to DDS, a logger of what arrives,
     and health. Drive it by hand with tools/sm-sim-drive. -->
<deployment name="sim" domain="43" transport="loopback">
  <service name="redis" type="redis-server"/>
  <service name="sim" type="exec" ready="none"
           command="${spacemind.bin}/sm-sim --redis-port ${redis.port} --satellite CAPSTONE --flavour threejs --publish-hz 2"/>

  <process name="gateway" restart="on-failure" max-restarts="3">
    <component name="gateway_redis" type="gateway.Redis">
      <param name="redis_port" value="${redis.port}"/>
    </component>
  </process>

  <process name="monitor" restart="on-failure" max-restarts="3">
    <component name="sensor_log" type="demo.SensorLogger"/>
  </process>

  <process name="health" restart="on-failure" max-restarts="3">
    <component name="health" type="health.Monitor"/>
  </process>
</deployment>
