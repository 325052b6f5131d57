<?xml version="1.0" encoding="UTF-8"?>
<!-- The tool layer on the embedded simulator: redis-server, sm-sim (AirSim capture semantics),
     gateway_redis, perception, control (with safety limits), knowledge, the tools endpoint and
     health. External MCP hosts connect with `spacemind mcp --domain 44` (stdio) or
     `spacemind mcp --domain 44 --http 8050` (Streamable HTTP on 127.0.0.1). -->
<deployment name="tools" domain="44" transport="loopback">
  <service name="redis" type="redis-server"/>
  <service name="sim" type="exec" ready="none"
           command="${spacemind.bin}/sm-sim --redis-port ${redis.port} --satellite CAPSTONE --flavour airsim --capture-on-start"/>

  <process name="io" restart="on-failure" max-restarts="3">
    <component name="gateway_redis" type="gateway.Redis">
      <param name="redis_port" value="${redis.port}"/>
    </component>
  </process>

  <process name="flight" restart="on-failure" max-restarts="3">
    <component name="perception" type="perception.Perception">
      <param name="hfov_deg" value="50"/>
    </component>
    <component name="control" type="control.Control">
      <param name="max_translation_m" value="3.0"/>
      <param name="max_rotation_deg" value="30"/>
      <param name="keep_out_m" value="1.0"/>
      <param name="observation_timeout_s" value="10"/>
    </component>
    <component name="knowledge" type="knowledge.Knowledge">
      <param name="satellite" value="CAPSTONE"/>
    </component>
    <component name="tools" type="tools.Tools">
      <param name="tool_profile" value="oracle_full"/>
    </component>
  </process>

  <process name="health" restart="on-failure" max-restarts="3">
    <component name="health" type="health.Monitor"/>
  </process>
</deployment>
