<?xml version="1.0" encoding="UTF-8"?>
<!-- The episode of deployment/episode.xml split across three hosts, as a lab would split it: the
     flight computer (the model server, perception, control, the agent, memory, the referee, health),
     the simulator PC (redis-server, sm-sim and gateway_redis: the "UE5 PC") and the ground station
     (the console, recording). Each host runs `spacemind launch episode_hosts.xml --host NAME`; only
     DDS crosses between them. The network test builds these hosts as network namespaces. -->
<deployment name="episode" extends="../../deployment/episode.xml" transport="tuned" security="none">
  <host name="flight" address="10.77.0.1"/>
  <host name="io" address="10.77.0.2"/>
  <host name="ground" address="10.77.0.3"/>

  <service name="redis" host="io"/>
  <service name="sim" host="io"/>
  <service name="vlm" host="flight"/>
  <process name="io" host="io"/>
  <process name="flight" host="flight"/>
  <process name="agent" host="flight"/>
  <process name="referee" host="flight"/>
  <process name="evolution" host="flight"/>
  <process name="health" host="flight"/>

  <service name="console" type="exec" host="ground"
           command="${spacemind.bin}/sm-ground console --port ${port} --url-file ${arg.episode_dir}/console-url.txt --record ${arg.episode_dir}/recording"/>
</deployment>
