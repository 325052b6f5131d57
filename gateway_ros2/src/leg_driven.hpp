// What gateway.Ros2 and lab.RedisExecutor do alike with a robot's ROS 2 cmd_vel: a LegExecutor
// writing Twists on the cmd_vel topic (leg_params.hpp), a motion planned as timed legs and queued or
// refused, the e-stop engaged (a zero Twist at once, every motion cancelled) and released, each with
// its counter and event. The components differ in where motions and stops come from (DDS, Redis).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "leg_executor.hpp"
#include "spacemind/core/component.hpp"
#include "spacemind/core/types.hpp"
#include "spacemind/motion/legs.hpp"

namespace sm::gateway_ros2 {

class LegDrivenComponent : public Component {
 protected:
  using RosTwist = ::geometry_msgs::msg::dds_::Twist_;
  using Component::Component;

  // In on_configure: the Twist writer on cmd_vel_topic and the executor (max_queued_motions).
  void make_leg_driver();
  // Plans dx, dy, dyaw as legs at these speeds and queues them; refused (counted, with an event)
  // when the e-stop is engaged or the queue is full. id: the motion's number; label: how events name it.
  void queue_motion(std::uint64_t id, const std::string& label, double dx, double dy, double dyaw, const motion::Speeds& speeds,
                    double rate_hz);
  void refuse(const std::string& label, const std::string& why);
  // The e-stop engaged: returns once the zero Twist is written; the latency from `received` is
  // telemetry and in the event.
  void engage_stop(const std::string& reason, std::chrono::steady_clock::time_point received);
  void release_stop(const std::string& reason);  // only when engaged
  void cancel_motions();                         // on_deactivate: a robot left moving is the one thing not to do

  std::unique_ptr<bus::Writer<RosTwist>> twist_;
  std::unique_ptr<LegExecutor> executor_;  // after twist_ (its sink); a derived class's readers that feed it go after

 private:
  void send_twist(const Velocity& v);  // by the leg executor with its lock held (never two at once)
};

}  // namespace sm::gateway_ros2
