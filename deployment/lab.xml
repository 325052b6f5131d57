<?xml version="1.0" encoding="UTF-8"?>
<!-- A hardware-in-the-loop lab session: the robot's sensor bridge and motion executor speak the
     Redis contract from the lab (reference-spec 1.4: camera stream on topic.img, LaserScan on
     latest_lidar_data, open-loop timed motion on topic.pose_change, no acknowledgement). This
     deployment starts no redis-server and no simulator. Differences from episode.xml, all args:
     - the lab tasks (lab-rendezvous, lab-search, lab-inspection) routed to the lab's
       skill gateway, the image-only lab tool profile, 3-DoF motion (dz, dpitch, droll refused);
     - completion=timed: a motion is done on the first frame received after its modelled execution
       (exec_* params of control: 0.3 m/s, 16 deg/s, 0.2 s settle), on this host's clock;
     - the operator approves each motion (spacemind operator, or the ground console) and holds the
       e-stop (control -> topic.stop; the robot's executor must subscribe to it);
     - no truth: the episode ends with the operator's verdict (verdict=operator);
     - the LaserScan in REP-103 (lidar_frame=rep103): y to the left, mirrored into the body frame.
       spacemind run --deployment deployment/lab.xml --console --set redis_host=192.168.1.20 -->
<deployment name="lab" domain="49" extends="episode.xml">
  <omit service="redis"/>
  <omit service="sim"/>
  <arg name="backend_simulated" default="false" doc="a robot: protocol=paper's motion envelope is refused"/>
  <arg name="redis_host" default="127.0.0.1" doc="the lab bridge's Redis host"/>
  <arg name="redis_port" default="6379" doc="the lab bridge's Redis port"/>
  <arg name="key_prefix" default="" doc="the sensor bridge's key prefix (its default is agv_test:; the paper's runs: empty)"/>
  <arg name="lidar_frame" default="rep103" doc="the sensor bridge writes the LaserScan in ROS's REP-103 frame (y left); gateway_redis turns it into the body frame that control's keep-out checks"/>
  <arg name="task" default="lab-rendezvous" doc="lab-rendezvous, lab-search or lab-inspection"/>
  <arg name="satellite" default="CAPSTONE" doc="the mock-up: CAPSTONE or Artemis (recorded; the operator judges)"/>
  <arg name="tool_profile" default="lab_nav_minimal" doc="tool profile (lab_nav_minimal, lab_nav_with_code)"/>
  <arg name="flavour" default="agv" doc="recorded only: a streaming camera, an unacknowledged open-loop executor"/>
  <arg name="completion" default="timed" doc="timed: the frame after the modelled execution counts, on this host's clock"/>
  <arg name="degrees_of_freedom" default="3" doc="the robot is planar"/>
  <arg name="approval" default="each" doc="each, translations or none"/>
  <arg name="approval_timeout" default="120" doc="longest wait for the operator per motion, s (then a safe hold)"/>
  <arg name="tool_timeout" default="180" doc="longer than approval_timeout plus the motion"/>
  <arg name="verdict" default="operator" doc="no truth in the lab: the operator's verdict ends the episode"/>
  <arg name="observation_timeout" default="15" doc="longest wait for a new frame, s"/>
  <arg name="max_translation" default="0.3" doc="the lab's steps: 0.05-0.20 m (the skills), at most 0.3 m"/>
  <arg name="keep_out" default="0.5" doc="the robot holds about 1 m from the mock-up: keep 0.5 m clear"/>
</deployment>
