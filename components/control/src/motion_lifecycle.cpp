#include "motion_lifecycle.hpp"

#include <cstdio>
#include <stdexcept>

namespace sm::control {

using nlohmann::json;
using tools::ToolResult;

namespace {

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

Clock::duration seconds(double s) { return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)); }

}  // namespace

json MotionLifecycle::ledger_json() const {
  return {{"used", ledger_.used()},
          {"unit", ledger_.unit_name()},
          {"budget", ledger_.budget()},
          {"motions", ledger_.motions()},
          {"last_command_id", ledger_.last_command_id()},
          {"last_step", ledger_.last_step()}};
}

std::optional<std::string> MotionLifecycle::refusal() {
  if (estop_) {
    fx_.count("refusals");
    return "Refused: the operator's emergency stop is engaged (" + estop_reason_ +
           "). No motion is executed until the operator resets it; nothing was sent. Hold and look at the next image.";
  }
  if (pending_)
    return "Refused: command " + std::to_string(pending_->m.id) +
           " is still waiting for its observation; wait for it before sending another motion.";
  if (awaiting_)
    return "Refused: command " + std::to_string(awaiting_->m.id) +
           " is still waiting for the operator's approval; wait for it before sending another motion.";
  return std::nullopt;
}

void MotionLifecycle::request(Motion m, MotionReply reply, Clock::time_point now) {
  if (auto why = refusal()) {  // the wiring asks first; a second motion must never slip through
    reply(ToolResult::error(*why));
    return;
  }
  if (needs_approval(cfg_.approval, m.d, m.r)) {
    const std::uint64_t id = m.id;
    const std::string summary = motion_summary(m.d, m.r);
    awaiting_ = Awaiting{std::move(m), std::move(reply), now + seconds(cfg_.approval_timeout_s)};
    fx_.approval(awaiting_->m, "pending", "", "");
    fx_.event(
        Level::Info, "approval_requested",
        "motion " + std::to_string(id) + " (" + summary + ") waits for the operator (" + fmt("%.0f", cfg_.approval_timeout_s) + " s)");
    return;
  }
  send(std::move(m), std::move(reply), now);
}

void MotionLifecycle::send(Motion m, MotionReply reply, Clock::time_point now) {
  auto published = fx_.publish(m);
  if (auto* why = std::get_if<std::string>(&published)) {
    reply(ToolResult::error(*why));
    return;
  }
  fx_.count("motions_sent");
  Pending p;
  p.stamp_ns = std::get<std::uint64_t>(published);
  p.sent = p.done_by = now;
  if (cfg_.timed) p.done_by += seconds(modelled_execution_s(cfg_.model, m.d, m.r.z));
  // The motion went out: a kinematic ledger counts it now (observed or not); an orbital one when the
  // backend reports what it spent.
  if (auto cost = ledger_.predicted_cost(m.d)) {
    ledger_.record(m.id, *cost, p.stamp_ns);
    fx_.ledger(ledger_);
  } else {
    p.propulsion_before = propulsion_used_;
  }
  p.m = std::move(m);
  p.reply = std::move(reply);
  pending_ = std::move(p);
}

std::optional<std::string> MotionLifecycle::not_awaiting(std::uint64_t id) const {
  if (awaiting_ && awaiting_->m.id == id) return std::nullopt;
  return "no motion " + std::to_string(id) + " is waiting for approval" +
         (awaiting_ ? " (motion " + std::to_string(awaiting_->m.id) + " is)" : " (none is)");
}

Outcome MotionLifecycle::approve(std::uint64_t id, const std::string& by, Clock::time_point now) {
  if (auto why = not_awaiting(id)) return {false, *why};
  Awaiting a = std::move(*awaiting_);
  awaiting_.reset();
  fx_.count("approvals");
  fx_.approval(a.m, "approved", by, "");
  a.m.text += " (approved by " + by + ")";
  send(std::move(a.m), std::move(a.reply), now);
  return {true, "motion " + std::to_string(id) + " approved" +
                    (pending_ && pending_->m.id == id ? " and sent" : ", but it could not be sent (see its result)")};
}

Outcome MotionLifecycle::deny(std::uint64_t id, const std::string& by, const std::string& reason) {
  if (auto why = not_awaiting(id)) return {false, *why};
  if (reason.empty()) return {false, "deny_motion needs a reason (the model reads it)"};
  Awaiting a = std::move(*awaiting_);
  awaiting_.reset();
  fx_.count("denials");
  fx_.approval(a.m, "denied", by, reason);
  const std::string summary = motion_summary(a.m.d, a.m.r);
  fx_.event(Level::Warning, "motion_denied", "motion " + std::to_string(id) + " (" + summary + ") denied by " + by + ": " + reason);
  ToolResult r = ToolResult::error("Denied by the operator: " + reason + ". The motion (" + summary +
                                   ") was not executed; the robot has not moved. Choose another action.");
  r.structured = {{"command_id", id}, {"sent", false}, {"denied", true}, {"reason", reason}};
  a.reply(r);
  return {true, "motion " + std::to_string(id) + " denied"};
}

Outcome MotionLifecycle::engage_estop(const std::string& reason) {
  const bool again = estop_;
  estop_ = true;
  estop_reason_ = reason;
  ++engagements_;
  const std::uint64_t cancelled = pending_ ? pending_->m.id : 0;
  fx_.stop(true, engagements_, cancelled, reason);  // first: the gateway stops the backend now
  fx_.count("estops");
  if (awaiting_) {
    Awaiting a = std::move(*awaiting_);
    awaiting_.reset();
    fx_.approval(a.m, "cancelled", "control", "e-stop: " + reason);
    ToolResult r = ToolResult::error("Cancelled: the operator engaged the emergency stop (" + reason + ") before the motion (" +
                                     motion_summary(a.m.d, a.m.r) + ") was approved; it was not executed.");
    r.structured = {{"command_id", a.m.id}, {"sent", false}, {"estop", true}};
    a.reply(r);
  }
  if (pending_) {
    Pending p = std::move(*pending_);
    pending_.reset();
    ToolResult r = ToolResult::error(p.m.text + " | INTERRUPTED: the operator engaged the emergency stop (" + reason +
                                     ") while it was executing; the robot was stopped part-way, so where it is now is unknown. "
                                     "Look at the next image before any other motion.");
    r.structured = {{"command_id", p.m.id}, {"sent", true}, {"completed", false}, {"estop", true}, {"delta_v", ledger_json()}};
    p.reply(r);
  }
  const std::string interrupted = cancelled ? ", motion " + std::to_string(cancelled) + " interrupted" : "";
  fx_.event(Level::Error, "estop_engaged", "e-stop engaged: " + reason + interrupted);
  return {true, again ? "e-stop already engaged (engaged again)"
                      : "e-stop engaged" + std::string(cancelled ? ": motion " + std::to_string(cancelled) + " interrupted" : "")};
}

Outcome MotionLifecycle::reset_estop(const std::string& by) {
  if (!estop_) return {true, "the e-stop is not engaged"};
  estop_ = false;
  fx_.stop(false, engagements_, 0, "reset by " + by);
  fx_.event(Level::Info, "estop_reset", "e-stop released by " + by);
  return {true, "e-stop released"};
}

// capture_stamp: stamped after the command (the backend's clock is ours). timed: received after the
// modelled end of the motion; the robot's stamp is not compared with anything of ours.
bool MotionLifecycle::observes(std::uint64_t stamp_ns, Clock::time_point arrived) const {
  if (cfg_.timed) return arrived >= pending_->done_by;
  return stamp_ns > pending_->stamp_ns;
}

void MotionLifecycle::frame(std::uint64_t stamp_ns, const std::string& name, Clock::time_point arrived) {
  if (!pending_) return;
  if (!observes(stamp_ns, arrived)) {
    fx_.count("stale_observations_ignored");
    return;
  }
  if (ledger_.unit() == DeltaVLedger::Unit::MetresPerSecond && !pending_->frame) {
    // the backend's delta-v comes with the same capture; complete when it is in
    pending_->frame = std::make_pair(stamp_ns, name);
    if (propulsion_stamp_ >= stamp_ns) complete();
    return;
  }
  if (!pending_->frame) pending_->frame = std::make_pair(stamp_ns, name);
  complete();
}

void MotionLifecycle::propulsion(std::uint64_t stamp_ns, double used_mps) {
  if (stamp_ns < propulsion_stamp_) return;
  propulsion_stamp_ = stamp_ns;
  propulsion_used_ = used_mps;
  if (pending_ && pending_->frame && propulsion_stamp_ >= pending_->frame->first) complete();
}

void MotionLifecycle::complete() {
  Pending p = std::move(*pending_);
  pending_.reset();
  if (ledger_.unit() == DeltaVLedger::Unit::MetresPerSecond) {
    const double before = p.propulsion_before.value_or(0.0);
    ledger_.record(p.m.id, std::max(0.0, propulsion_used_.value_or(before) - before), p.stamp_ns);
    fx_.ledger(ledger_);
  }
  fx_.count("motions_completed");
  p.reply(ToolResult::text(
      p.m.text + " | observation received (frame " + p.frame->second + ")",
      {{"command_id", p.m.id}, {"observation_stamp_ns", p.frame->first}, {"completed", true}, {"delta_v", ledger_json()}}));
}

void MotionLifecycle::tick(Clock::time_point now) {
  expire_approval(now);
  expire_observation(now);
}

void MotionLifecycle::expire_approval(Clock::time_point now) {
  if (!awaiting_ || now < awaiting_->deadline) return;
  Awaiting a = std::move(*awaiting_);
  awaiting_.reset();
  fx_.count("approval_timeouts");
  const std::string t = fmt("%.0f", cfg_.approval_timeout_s), summary = motion_summary(a.m.d, a.m.r);
  fx_.approval(a.m, "timed_out", "control", "no decision within " + t + " s");
  fx_.event(Level::Warning, "approval_timeout",
            "motion " + std::to_string(a.m.id) + " not decided within " + t + " s: not executed (safe hold)");
  ToolResult r = ToolResult::error("No operator decision on the motion (" + summary + ") within " + t +
                                   " s: it was not executed and the robot holds where it is.");
  r.structured = {{"command_id", a.m.id}, {"sent", false}, {"approval_timed_out", true}};
  a.reply(r);
}

void MotionLifecycle::expire_observation(Clock::time_point now) {
  if (!pending_) return;
  const double waited = std::chrono::duration<double>(now - pending_->sent).count();
  // timed: the wait for a frame starts when the robot has stopped
  const double since_done = std::chrono::duration<double>(now - pending_->done_by).count();
  // Half-way without an observation, the command may never have reached the backend (the gateway
  // died and was restarted while it was on its way): the same sample once more. The gateway
  // forwards a command only once (its stamp is kept in Redis), so a motion is never made twice.
  // Not for a streaming robot (timed completion: the lab's AGV, a ROS 2 robot): its bridge is not
  // ours to dedupe, and a lost command there ends as unobserved, which is safe.
  if (!cfg_.timed && !pending_->resent && !pending_->frame && since_done >= cfg_.observation_timeout_s / 2) {
    pending_->resent = true;
    if (fx_.republish(pending_->m)) {
      fx_.count("motions_resent");
      fx_.event(Level::Warning, "motion_resent",
                "no observation of command " + std::to_string(pending_->m.id) + " after " + fmt("%.1f", since_done) + " s: sent once more");
    }
  }
  if (since_done < cfg_.observation_timeout_s) return;
  if (pending_->frame) {  // cw: the frame came but its propulsion report did not
    fx_.event(Level::Warning, "delta_v_unknown",
              "no propulsion report with the observation of command " + std::to_string(pending_->m.id) + "; its delta-v is not counted");
    pending_->propulsion_before = propulsion_used_;  // counts nothing
    complete();
    return;
  }
  Pending p = std::move(*pending_);
  pending_.reset();
  fx_.count("motions_unobserved");
  fx_.event(Level::Warning, "observation_timeout",
            "no observation newer than command " + std::to_string(p.m.id) + " after " + fmt("%.1f", waited) + " s");
  ToolResult r = ToolResult::error(p.m.text + " | but no observation newer than the command arrived within " + fmt("%.1f", waited) +
                                   " s: its effect is unknown; hold and check the next image.");
  r.structured = {{"command_id", p.m.id}, {"sent", true}, {"completed", false}, {"delta_v", ledger_json()}};
  p.reply(r);
}

void MotionLifecycle::begin_episode(DeltaVLedger fresh, std::uint64_t not_before_ns) {
  if (pending_) throw std::runtime_error("motion " + std::to_string(pending_->m.id) + " is still waiting for its observation");
  if (awaiting_) throw std::runtime_error("motion " + std::to_string(awaiting_->m.id) + " is still waiting for the operator");
  ledger_ = fresh;
  if (propulsion_stamp_ < not_before_ns) propulsion_used_.reset(), propulsion_stamp_ = not_before_ns;
  fx_.ledger(ledger_);
}

void MotionLifecycle::reset_ledger() {
  ledger_.reset();
  fx_.ledger(ledger_);
}

}  // namespace sm::control
