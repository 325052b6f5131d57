<?xml version="1.0" encoding="UTF-8"?>
<!-- A lab session with a robot that already speaks ROS 2 (Humble's wire format): no Redis bridge and
     no executor script, only the robot's drivers (a camera, a LaserScan, a base on cmd_vel).
     lab.xml with its io process hosting gateway.Ros2 instead of gateway.Redis
     (gateway_ros2/README.md: the topic and type names on the wire). The domain must be the robot's
     ROS_DOMAIN_ID (spacemind run - -domain N) and the transport must reach the robot's network.
       spacemind run --deployment deployment/lab-ros2.xml --task lab-rendezvous --domain 0 --console -->
<deployment name="lab-ros2" domain="0" transport="tuned" extends="lab.xml">
  <arg name="camera_format" default="raw" doc="raw (sensor_msgs/Image) or compressed (sensor_msgs/CompressedImage)"/>
  <arg name="camera_topic" default="/camera/image_raw" doc="the robot's camera topic (ROS name)"/>
  <arg name="scan_topic" default="/scan" doc="the robot's LaserScan topic"/>
  <arg name="cmd_vel_topic" default="/cmd_vel" doc="the robot's velocity command topic"/>
  <process name="io" restart="on-failure" max-restarts="3">
    <component name="gateway_ros2" type="gateway.Ros2">
      <param name="camera_format" value="${arg.camera_format}"/>
      <param name="camera_topic" value="${arg.camera_topic}"/>
      <param name="scan_topic" value="${arg.scan_topic}"/>
      <param name="cmd_vel_topic" value="${arg.cmd_vel_topic}"/>
      <param name="linear_mps" value="0.3"/>      <!-- = control's exec_linear_mps -->
      <param name="angular_degps" value="16"/>    <!-- = control's exec_angular_degps -->
      <param name="settle_s" value="0.2"/>        <!-- = control's exec_settle_s -->
    </component>
  </process>
</deployment>
