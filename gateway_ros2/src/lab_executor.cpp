// lab.RedisExecutor: a robot-side motion executor of ours, for a lab PC whose robot is driven
// through the Redis contract rather than by gateway.Ros2. It takes topic.pose_change (the
// reference's motion topic) and topic.stop (SpaceMind's e-stop, which the reference's executor
// ignores) from the robot's Redis and drives the robot over ROS 2's cmd_vel on the DDS wire:
// dx, then dy, then dyaw as timed Twist legs (libs/motion's plan, the leg executor gateway.Ros2
// uses), each stopped and settled, one motion at a time. topic.stop engaged: a zero Twist at once,
// the running and every queued motion cancelled, motion refused until released. A stop message
// that cannot be read engages the stop (it fails closed). Runs on the lab PC (deployment/lab-pc.xml).
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "leg_driven.hpp"
#include "leg_executor.hpp"
#include "leg_params.hpp"
#include "ros2_conversion.hpp"
#include "ros2_qos.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"

namespace sm::gateway {

namespace {
namespace ros = ::sm::gateway_ros2;
namespace ct = ::sm::contract;
using RosTwist = ::geometry_msgs::msg::dds_::Twist_;
using ros::kRosCommandQos;
}  // namespace

class RedisExecutor : public ros::LegDrivenComponent {
 public:
  explicit RedisExecutor(Context ctx) : LegDrivenComponent(std::move(ctx), info()) {}
  ~RedisExecutor() override {
    stop_listener();
    stop();
  }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "lab.RedisExecutor",
        "The lab robot's executor: Redis topic.pose_change and topic.stop in, timed cmd_vel Twists out (for a robot without gateway.Ros2)",
        ros::with_leg_params(
            {
                ParamSpec::String("redis_host", "127.0.0.1", "the robot's Redis host").fixed(),
                ParamSpec::Int("redis_port", 6379, "", "its port").range(1, 65535).fixed(),
                ParamSpec::String("redis_password_file", "", "a file holding its password (AUTH; mode 600), empty for none").fixed(),
                ParamSpec::String("redis_password_env", "", "or: the environment variable holding it").fixed(),
            },
            true),
        {
            PortSpec::publishes<RosTwist>(
                "rt/cmd_vel", kRosCommandQos,
                "each leg's velocity at cmd_rate_hz, then a zero Twist (REP-103: +x forward, +y left, +z yaw left)"),
        },
        {},
        {{"motion_refused", ::sm::Severity::SEVERITY_WARNING, "a motion not executed: unreadable, the e-stop engaged, or the queue full"},
         {"non_planar_ignored", ::sm::Severity::SEVERITY_WARNING, "dz, dpitch or droll of a motion ignored (the robot is planar)"},
         {"estop_engaged", ::sm::Severity::SEVERITY_WARNING, "topic.stop engaged: zero Twist sent, motions cancelled"},
         {"estop_released", ::sm::Severity::SEVERITY_INFO, "topic.stop released"},
         {"redis_lost", ::sm::Severity::SEVERITY_ERROR, "the robot's Redis cannot be reached: no motion can come (reconnecting)"}},
        {{"motions_received", "", ""},
         {"motions_refused", "", ""},
         {"motions_completed", "", ""},
         {"motions_cancelled", "", ""},
         {"twists_sent", "", ""},
         {"twists_lost", "", ""},
         {"stops", "", "e-stop engagements acted on"},
         {"stop_latency_ms", "ms", "from receiving an engaged topic.stop to its zero Twist written", true}},
    };
    return i;
  }

 protected:
  void on_configure() override {
    redis_.host = params().get_string("redis_host");
    redis_.port = static_cast<int>(params().get_int("redis_port"));
    std::string perr;
    auto password = redis::read_password(params().get_string("redis_password_file"), params().get_string("redis_password_env"), &perr);
    if (!password) throw std::runtime_error(perr);
    redis_.password = *password;
    speeds_ = {params().get_double("linear_mps"), params().get_double("angular_degps"), params().get_double("settle_s")};
    rate_hz_ = params().get_double("cmd_rate_hz");
    make_leg_driver();
  }
  void on_activate() override {
    running_ = true;
    listener_ = std::thread([this] { listen(); });
  }
  void on_deactivate() override {
    stop_listener();
    cancel_motions();
  }

 private:
  void stop_listener() {
    running_ = false;
    if (listener_.joinable()) listener_.join();
  }

  // The listener thread: subscribes, reads, reconnects; every read is bounded so a stop is seen.
  void listen() {
    bool lost_said = false;
    while (running_) {
      redis::Client sub;
      std::string err;
      if (!sub.connect(redis_, &err) || !sub.subscribe({ct::kPoseChangeChannel, ct::kStopChannel}, &err)) {
        if (!lost_said) emit_event(::sm::Severity::SEVERITY_ERROR, "redis_lost", err), lost_said = true;
        for (int i = 0; i < 10 && running_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));  // reconnect back-off, bounded
        continue;
      }
      lost_said = false;
      while (running_) {
        std::vector<redis::Message> msgs;
        if (!sub.read_messages(&msgs, 100, &err)) break;
        for (const auto& m : msgs) on_message(m);
      }
    }
  }

  void on_message(const redis::Message& m) {
    std::string err;
    if (m.channel == ct::kStopChannel) {
      auto st = ct::parse_stop(m.payload, &err);
      if (!st) return engage("topic.stop could not be read (" + err + "): engaged, as a stop must");
      if (st->engaged) return engage(st->reason);
      return release_stop(st->reason);
    }
    count("motions_received");
    auto c = ct::parse_pose_change(m.payload, &err);
    if (!c) return refuse("?", err);
    const std::string id = c->timestamp.empty() ? "?" : c->timestamp;
    if (c->dz != 0 || c->dpitch != 0 || c->droll != 0)
      emit_event(::sm::Severity::SEVERITY_WARNING, "non_planar_ignored",
                 "motion " + id + ": dz, dpitch and droll ignored (the robot moves in x, y and yaw only)");
    queue_motion(++motions_, id, c->dx, c->dy, c->dyaw, speeds_, rate_hz_);
  }

  void engage(const std::string& reason) { engage_stop(reason, std::chrono::steady_clock::now()); }

  redis::Options redis_;
  motion::Speeds speeds_;
  double rate_hz_ = 20;
  std::uint64_t motions_ = 0;  // listener thread
  std::atomic<bool> running_{false};
  std::thread listener_;  // last: it uses everything above
};
SM_REGISTER_COMPONENT(RedisExecutor)

}  // namespace sm::gateway
