#include "leg_driven.hpp"

#include <cstdio>
#include <stdexcept>

#include "ros2_qos.hpp"

namespace sm::gateway_ros2 {

void LegDrivenComponent::make_leg_driver() {
  std::string err;
  auto topic = dds_topic_name(params().get_string("cmd_vel_topic"), &err);
  if (!topic) throw std::runtime_error("cmd_vel_topic: " + err);
  twist_ = std::make_unique<bus::Writer<RosTwist>>(participant(), *topic, kRosCommandQos);
  executor_ =
      std::make_unique<LegExecutor>([this](const Velocity& v) { send_twist(v); },
                                    [this](std::uint64_t, bool completed) { count(completed ? "motions_completed" : "motions_cancelled"); },
                                    static_cast<std::size_t>(params().get_int("max_queued_motions")));
}

void LegDrivenComponent::queue_motion(std::uint64_t id, const std::string& label, double dx, double dy, double dyaw,
                                      const motion::Speeds& speeds, double rate_hz) {
  LegExecutor::Motion m;
  m.id = id;
  m.legs = plan_legs(dx, dy, dyaw, speeds);
  m.rate_hz = rate_hz;
  m.settle_s = speeds.settle_s;
  switch (executor_->enqueue(std::move(m))) {
    case LegExecutor::Queued::Yes: return;
    case LegExecutor::Queued::Engaged: return refuse(label, "the e-stop is engaged (waiting for its release)");
    case LegExecutor::Queued::Full: return refuse(label, "max_queued_motions motions already wait");
  }
}

void LegDrivenComponent::refuse(const std::string& label, const std::string& why) {
  count("motions_refused");
  emit_event(::sm::Severity::SEVERITY_WARNING, "motion_refused", "motion " + label + " not executed: " + why);
}

void LegDrivenComponent::engage_stop(const std::string& reason, std::chrono::steady_clock::time_point received) {
  const std::size_t cancelled = executor_->stop_now();  // returns once the zero Twist is written
  const double latency_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - received).count();
  count("stops");
  telemetry("stop_latency_ms", latency_ms, "ms");
  char b[120];
  std::snprintf(b, sizeof b, "zero Twist %.3f ms after the stop arrived; %zu motion(s) cancelled: ", latency_ms, cancelled);
  emit_event(::sm::Severity::SEVERITY_WARNING, "estop_engaged", b + reason);
}

void LegDrivenComponent::release_stop(const std::string& reason) {
  if (!executor_->engaged()) return;
  executor_->release();
  emit_event(::sm::Severity::SEVERITY_INFO, "estop_released", "e-stop released: " + reason);
}

void LegDrivenComponent::cancel_motions() {
  if (executor_) executor_->cancel();
}

void LegDrivenComponent::send_twist(const Velocity& v) {
  RosTwist t;
  t.linear().x(v.vx), t.linear().y(v.vy), t.angular().z(v.wz);
  count(twist_->forward(t) ? "twists_sent" : "twists_lost");  // a ROS message: no header of ours
}

}  // namespace sm::gateway_ros2
