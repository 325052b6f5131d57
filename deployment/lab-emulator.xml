<?xml version="1.0" encoding="UTF-8"?>
<!-- A lab session rehearsed on the AGV emulator: lab.xml, plus a redis-server and sm-sim in its agv
     flavour (streaming camera at 10 Hz with the Gemini 2's 86 degree field of view, open-loop
     timed motion with command latency, acceleration limits, odometry drift and the topic.stop
     input, the mock-up at 1 m). The operator is still needed: spacemind operator script
     campaigns/operators/approve-all.json - -measure-from-truth (or a person at the console). -->
<deployment name="lab-emulator" domain="50" extends="lab.xml">
  <service name="redis" type="redis-server"/>
  <service name="sim" type="exec" ready="none" scene-reset="true"
           command="${spacemind.bin}/sm-sim --redis-port ${redis.port} --satellite ${arg.satellite} --flavour agv --lidar-frame ${arg.lidar_frame} --seed ${arg.seed} --task ${arg.task} --condition ${arg.condition} --fov 86 --mockup-diameter-m 1.0 --clock-offset-s ${arg.clock_offset} --command-latency-s 0.05 --agv-accel-mps2 ${arg.agv_accel} --agv-angular-accel-degps2 60 --agv-drift-pct ${arg.agv_drift_pct} --outage-after ${arg.sensor_outage_after} --truth-log ${arg.episode_dir}/sim-truth.jsonl"/>
  <arg name="redis_host" default="${redis.host}"/>
  <arg name="redis_port" default="${redis.port}"/>
  <arg name="clock_offset" default="0" doc="the emulated robot's clock offset, s"/>
  <arg name="agv_accel" default="1.0" doc="the emulated robot's acceleration limit, m/s^2"/>
  <arg name="agv_drift_pct" default="2" doc="the emulated robot's odometry error per leg, percent"/>
</deployment>
