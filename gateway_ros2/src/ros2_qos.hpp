// The ROS 2 QoS profiles the robot's topics use, stated once for gateway.Ros2 and lab.RedisExecutor.
#pragma once

#include "spacemind/core/qos.hpp"

namespace sm::gateway_ros2 {

// ROS 2's sensor-data profile (rmw_qos_profile_sensor_data): best effort, volatile, keep last 5. A
// best-effort reader also matches a robot that publishes reliable (ROS 2's default profile).
constexpr bus::QosSpec kRosSensorQos{false, false, 5};
// ROS 2's default profile, as a base driver's cmd_vel subscription has it: reliable, volatile, keep last 10.
constexpr bus::QosSpec kRosCommandQos{true, false, 10};

}  // namespace sm::gateway_ros2
