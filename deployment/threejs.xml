<?xml version="1.0" encoding="UTF-8"?>
<!-- The episode against the Three.js environment (bridge/index.ts with its browser renderer) and its
     Redis, started outside this deployment. The bridge also captures every 500 ms, so a frame can
     predate a command's effect: completion stays capture_stamp (a frame counts only when its stamp
     is after the command), which needs the bridge's clock to be this host's (run it here, or keep
     the clocks synchronised). Truth: latest_pose_truth, as the bridge writes it.
       spacemind run --deployment deployment/threejs.xml --set redis_port=6379 -->
<deployment name="threejs" domain="48" extends="episode.xml">
  <omit service="redis"/>
  <omit service="sim"/>
  <arg name="backend_simulated" default="false" doc="true marks the external Three.js environment as a simulator: only then does protocol=paper fly the reference's motion envelope"/>
  <arg name="redis_host" default="127.0.0.1" doc="the bridge's Redis host"/>
  <arg name="redis_port" default="6379" doc="the bridge's Redis port"/>
  <arg name="flavour" default="threejs" doc="recorded only: periodic captures at 2 Hz plus one per command"/>
</deployment>
