<?xml version="1.0" encoding="UTF-8"?>
<!-- The episode against an external backend: the UE5/AirSim bridge (fly_redis.py) and its Redis run
     elsewhere (another machine, or started by hand); this deployment starts no redis-server and no
     simulator. Everything else is episode.xml's: the same components, tools and referee.
     Truth: the bridge writes latest_pose_truth (position, attitude, relative position; no surface
     distance, no contact signal), so the referee judges from that contract-only truth and the
     scan's nearest return, and says so in the verdict (distance_source, collisions: unknown).
       spacemind run --deployment deployment/ue5.xml --set redis_host=10.0.0.5 --set redis_port=6379 -->
<deployment name="ue5" domain="47" extends="episode.xml">
  <omit service="redis"/>
  <omit service="sim"/>
  <arg name="redis_host" default="127.0.0.1" doc="the bridge's Redis host"/>
  <arg name="redis_port" default="6379" doc="the bridge's Redis port (the reference's is fixed at 6379)"/>
  <arg name="flavour" default="airsim" doc="recorded only: the backend captures after every command (AirSim)"/>
  <arg name="backend_simulated" default="false" doc="true marks the external backend as a simulator (UE5/AirSim): only then does protocol=paper fly the reference's motion envelope"/>
</deployment>
