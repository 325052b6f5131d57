// Control's motion lifecycle as a plain state machine: a motion that passed the safety limits is
// held for the operator (approval) or sent; a sent motion completes on its observation (and, for an
// orbital ledger, the backend's propulsion report), is sent once more half-way through the
// observation timeout, or ends unobserved; the e-stop cancels what waits and interrupts what runs.
//
//   request ──(approval)──> awaiting ──approve──> pending ──frame (+ propulsion)──> completed
//      │                      │ deny / timeout / e-stop          │ half-way: resend (capture_stamp only)
//      └──────────────────────┴──────────> replied               └ timeout ──> unobserved / e-stop ──> interrupted
//
// Inputs are method calls that carry the time (an injected clock: the machine never reads one);
// outputs go to a MotionEffects (publish, approval record, stop, ledger, events, counters) and to each
// motion's reply. No DDS: control.cpp is the wiring, and the tests drive the machine synchronously,
// event in, outputs out.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <variant>

#include "execution_model.hpp"
#include "safety_limits.hpp"
#include "spacemind/tools/tool_registry.hpp"

namespace sm::control {

using Clock = std::chrono::steady_clock;
using MotionReply = std::function<void(tools::ToolResult)>;

// A motion that passed every safety limit.
struct Motion {
  std::uint64_t id = 0;
  Vec d, r;          // translation m, rotation deg (pitch, roll, yaw), body frame
  std::string text;  // the opening of its result: "Position change sent: dx=..."
};

struct LifecycleConfig {
  bool timed = false;    // completion=timed: observed by a frame received after the modelled end
  ExecutionModel model;  // timed: the robot's executor
  Approval approval = Approval::None;
  double approval_timeout_s = 120;  // then the motion is not executed (safe hold)
  double observation_timeout_s = 10;
};

enum class Level { Info, Warning, Error };

// What the machine asks of its surroundings.
class MotionEffects {
 public:
  virtual ~MotionEffects() = default;
  // Publishes the motion: its stamp (ns) when it went out, else why it did not (the model reads it).
  virtual std::variant<std::uint64_t, std::string> publish(const Motion& m) = 0;
  // The same sample once more (same id and stamp); false when it could not be written.
  virtual bool republish(const Motion& m) = 0;
  // The operator's view of a motion: pending, approved, denied, timed_out, cancelled.
  virtual void approval(const Motion& m, const std::string& state, const std::string& by, const std::string& reason) = 0;
  virtual void stop(bool engaged, std::uint32_t engagements, std::uint64_t cancelled_id, const std::string& reason) = 0;
  virtual void ledger(const DeltaVLedger& l) = 0;
  virtual void event(Level level, const std::string& name, const std::string& text) = 0;
  virtual void count(const std::string& counter) = 0;
};

// The answer to an operator's command.
struct Outcome {
  bool ok = true;
  std::string message;
};

class MotionLifecycle {
 public:
  MotionLifecycle(LifecycleConfig cfg, DeltaVLedger ledger, MotionEffects& fx) : cfg_(std::move(cfg)), ledger_(ledger), fx_(fx) {}

  void set_config(LifecycleConfig cfg) { cfg_ = std::move(cfg); }
  const LifecycleConfig& config() const { return cfg_; }

  // Before a new motion is even checked: why it cannot be taken now (the e-stop, counted as a
  // refusal; a motion in flight or waiting), or nullopt.
  std::optional<std::string> refusal();
  // A motion that passed the limits: held for the operator when the config says so, else sent.
  void request(Motion m, MotionReply reply, Clock::time_point now);

  Outcome approve(std::uint64_t id, const std::string& by, Clock::time_point now);
  Outcome deny(std::uint64_t id, const std::string& by, const std::string& reason);
  // reason: as the operator gave it, with who they are (the stop record carries it).
  Outcome engage_estop(const std::string& reason);
  Outcome reset_estop(const std::string& by);

  // A frame: stamped by the backend, received at `arrived` on this host's clock.
  void frame(std::uint64_t stamp_ns, const std::string& name, Clock::time_point arrived);
  // cw: the backend's delta-v used, reported with a capture.
  void propulsion(std::uint64_t stamp_ns, double used_mps);
  // Approval and observation timeouts, and the half-way resend.
  void tick(Clock::time_point now);

  // Warm episodes: a fresh ledger; propulsion reports before not_before_ns are the last episode's.
  // Throws std::runtime_error while a motion is in flight or waits for the operator.
  void begin_episode(DeltaVLedger fresh, std::uint64_t not_before_ns);
  void reset_ledger();

  const DeltaVLedger& ledger() const { return ledger_; }
  nlohmann::json ledger_json() const;
  bool estopped() const { return estop_; }
  // The motion in flight or waiting, 0 when none.
  std::uint64_t pending_id() const { return pending_ ? pending_->m.id : 0; }
  std::uint64_t awaiting_id() const { return awaiting_ ? awaiting_->m.id : 0; }
  // Why approve/deny cannot apply to id, or nullopt when that motion is the one waiting.
  std::optional<std::string> not_awaiting(std::uint64_t id) const;

 private:
  struct Awaiting {
    Motion m;
    MotionReply reply;
    Clock::time_point deadline;
  };
  struct Pending {
    Motion m;
    std::uint64_t stamp_ns = 0;
    Clock::time_point sent, done_by;  // done_by: when the robot has stopped (timed: modelled; else: sent)
    MotionReply reply;
    std::optional<double> propulsion_before;                     // cw: the backend's figure when sent
    std::optional<std::pair<std::uint64_t, std::string>> frame;  // the observation (cw: waiting for its report)
    bool resent = false;
  };

  void send(Motion m, MotionReply reply, Clock::time_point now);
  bool observes(std::uint64_t stamp_ns, Clock::time_point arrived) const;
  void complete();
  void expire_approval(Clock::time_point now);
  void expire_observation(Clock::time_point now);

  LifecycleConfig cfg_;
  DeltaVLedger ledger_;
  MotionEffects& fx_;
  std::optional<Awaiting> awaiting_;
  std::optional<Pending> pending_;
  bool estop_ = false;
  std::string estop_reason_;
  std::uint32_t engagements_ = 0;
  std::optional<double> propulsion_used_;
  std::uint64_t propulsion_stamp_ = 0;
};

}  // namespace sm::control
