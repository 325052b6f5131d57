<?xml version="1.0" encoding="UTF-8"?>
<!-- The lab PC's side of a lab session driven through the Redis contract (lab.xml on the flight
     computer): lab.RedisExecutor takes topic.pose_change and topic.stop from the robot's Redis and
     drives the robot's base over ROS 2's cmd_vel, dx then dy then dyaw as timed legs at the speeds
     control's timed model expects. Unlike the reference's executor it honours topic.stop: the
     console's e-stop stops the robot at once. For a robot without a ROS 2 path of SpaceMind's own
     (gateway.Ros2, lab-ros2.xml). The domain must be the robot's ROS_DOMAIN_ID and the transport
     must reach the robot's network.
       spacemind launch deployment/lab-pc.xml --domain 0 --arg redis_host=127.0.0.1 -->
<deployment name="lab-pc" domain="0" transport="tuned">
  <arg name="redis_host" default="127.0.0.1" doc="the robot's Redis (the one its sensor bridge writes and lab.xml's gateway reads)"/>
  <arg name="redis_port" default="6379" doc="its port"/>
  <arg name="redis_password_file" default="" doc="a file holding its password (AUTH; mode 600), empty for none: never the password itself, which argv and logs would show"/>
  <arg name="redis_password_env" default="" doc="or: the environment variable holding its password"/>
  <arg name="cmd_vel_topic" default="/cmd_vel" doc="the robot's velocity command topic (ROS name)"/>
  <process name="executor" restart="on-failure" max-restarts="3">
    <component name="lab_executor" type="lab.RedisExecutor">
      <param name="redis_host" value="${arg.redis_host}"/>
      <param name="redis_port" value="${arg.redis_port}"/>
      <param name="redis_password_file" value="${arg.redis_password_file}"/>
      <param name="redis_password_env" value="${arg.redis_password_env}"/>
      <param name="cmd_vel_topic" value="${arg.cmd_vel_topic}"/>
    </component>
  </process>
</deployment>
