// What gateway.Ros2 and lab.RedisExecutor share: the params of their LegExecutor (the cmd_vel topic,
// each leg's speeds and settle, the Twist rate, the queue), declared once.
#pragma once

#include <vector>

#include "spacemind/motion/legs.hpp"
#include "spacemind/params/params.hpp"

namespace sm::gateway_ros2 {

// `own` followed by the leg params; `fixed_speeds`: the speeds and rate cannot change after configure.
inline std::vector<ParamSpec> with_leg_params(std::vector<ParamSpec> own, bool fixed_speeds) {
  auto maybe_fixed = [&](ParamSpec p) { return fixed_speeds ? std::move(p.fixed()) : std::move(p); };
  own.push_back(ParamSpec::String("cmd_vel_topic", "/cmd_vel", "the ROS 2 topic the robot takes geometry_msgs/Twist on").fixed());
  own.push_back(maybe_fixed(
      ParamSpec::Double("linear_mps", motion::kLinearMps, "m/s", "forward and lateral speed of a leg (control's exec_linear_mps)")
          .range(0.01, 20)));
  own.push_back(
      maybe_fixed(ParamSpec::Double("angular_degps", motion::kAngularDegps, "deg/s", "yaw rate of a leg (control's exec_angular_degps)")
                      .range(0.1, 720)));
  own.push_back(maybe_fixed(
      ParamSpec::Double("settle_s", motion::kSettleS, "s", "after each leg's zero Twist, before the next (control's exec_settle_s)")
          .range(0, 10)));
  own.push_back(
      maybe_fixed(ParamSpec::Double("cmd_rate_hz", 20.0, "Hz", "how often a leg's Twist is sent (base drivers stop when it stops coming)")
                      .range(1, 200)));
  own.push_back(
      ParamSpec::Int("max_queued_motions", 4, "", "motions that may wait behind the running one; more are refused").range(1, 64).fixed());
  return own;
}

}  // namespace sm::gateway_ros2
