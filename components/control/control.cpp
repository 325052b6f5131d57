// control.Control: the motion and exposure tools, with the safety limits a deployment declares
// (src/safety_limits.hpp), and the owner of the episode's delta-v ledger. A command that breaks a
// limit is refused with a message the model can act on; it is never clipped and never sent. A
// motion reports completion only when an observation newer than the command has arrived (a small
// FrameNotice, not the frame itself; no stale frames, no fixed sleeps): stamped after it, or, for a
// streaming robot that never acknowledges (completion=timed), received after its modelled end. Every motion reply, the
// DeltaVLedger topic and the delta_v_used telemetry point carry the same ledger.
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <cstdio>

#include "execution_model.hpp"
#include "safety_limits.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "tool_backend.hpp"

namespace sm::control {

using tools::json;
using tools::ToolResult;

namespace {
std::string fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}
// An input schema of numbers, every one required and nothing else allowed.
json numbers_schema(const std::vector<std::pair<const char*, const char*>>& args) {
  json props = json::object(), required = json::array();
  for (const auto& [name, description] : args) {
    props[name] = {{"type", "number"}, {"description", description}};
    required.push_back(name);
  }
  return {{"type", "object"}, {"properties", props}, {"required", required}, {"additionalProperties", false}};
}
}  // namespace

class Control : public tools::ToolBackend {
 public:
  explicit Control(Context ctx) : ToolBackend(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "control.Control",
        "Motion and exposure tools with safety limits; completion on a newer observation; the delta-v ledger",
        {
            ParamSpec::Double("max_translation_m", 3.0, "m", "largest translation per step").range(0.01, 100),
            ParamSpec::Double("max_rotation_deg", 45.0, "deg", "largest rotation per step (the combined angle of its axes)").range(0.1, 180),
            ParamSpec::Double("keep_out_m", 1.0, "m", "closest allowed distance of the camera's path to any LiDAR return").range(0, 100),
            ParamSpec::Double("blind_step_m", 0.25, "m", "longest translation allowed without a fresh LiDAR scan with returns").range(0, 10),
            ParamSpec::Double("scan_wait_s", 0.5, "s", "longest wait for the scan of the newest frame before checking a translation").range(0, 10),
            ParamSpec::Double("delta_v_budget", 0.0, "m or m/s", "the episode's delta-v budget in the ledger's unit, 0 = none").range(0, 1e6),
            ParamSpec::String("dynamics", "kinematic", "kinematic (ledger in m: Euclidean per translation) or cw (ledger in m/s: the backend's report)")
                .one_of({"kinematic", "cw"})
                .fixed(),
            ParamSpec::Double("exposure_min_ev", -3.0, "EV", "lowest exposure").range(-20, 0),
            ParamSpec::Double("exposure_max_ev", 3.0, "EV", "highest exposure").range(0, 20),
            ParamSpec::Double("observation_timeout_s", 10.0, "s", "wait for an observation newer than a motion (timed: after its modelled end)").range(0.1, 120),
            ParamSpec::String("completion", "capture_stamp",
                              "capture_stamp: a motion completes on the first frame stamped after it (a backend that captures on command, "
                              "on our clock); timed: on the first frame received after its modelled execution, on this host's clock (a "
                              "streaming robot that never acknowledges; its clock may be off)")
                .one_of({"capture_stamp", "timed"}),
            ParamSpec::String("degrees_of_freedom", "6", "6, or 3 for a planar robot (dx, dy, dyaw; dz, dpitch, droll refused with a reason)")
                .one_of({"6", "3"}),
            ParamSpec::Double("exec_linear_mps", 0.3, "m/s", "timed: the robot's forward and lateral speed").range(0.01, 20),
            ParamSpec::Double("exec_angular_degps", 16.0, "deg/s", "timed: the robot's yaw rate").range(0.1, 720),
            ParamSpec::Double("exec_settle_s", 0.2, "s", "timed: stop and settle after each leg of a motion").range(0, 10),
            ParamSpec::Double("exec_latency_s", 0.1, "s", "timed: from sending a motion to the robot moving (say more, never less)").range(0, 10),
            ParamSpec::String("approval", "none",
                              "operator in the loop: each (every motion waits for approve_motion or deny_motion), translations "
                              "(only motions that translate), none")
                .one_of({"none", "each", "translations"}),
            ParamSpec::Double("approval_timeout_s", 120, "s",
                              "longest wait for the operator's decision; then the motion is not executed (safe hold). Keep it below "
                              "the agent's tool_timeout_s")
                .range(1, 3600),
        },
        {
            PortSpec::publishes<::sm::PoseChange>(topics::kPoseChange, bus::QosPreset::Command, "motion commands (body frame, m and rad, command id)"),
            PortSpec::publishes<::sm::Exposure>(topics::kExposure, bus::QosPreset::Command, "exposure commands (EV)"),
            PortSpec::publishes<::sm::DeltaVLedger>(topics::kDeltaVLedger, bus::QosPreset::State, "the delta-v ledger after every change (late joiners get the last)"),
            PortSpec::publishes<::sm::MotionStop>(topics::kMotionStop, bus::QosPreset::State, "the latched e-stop: engaged at once to the gateway, which stops the backend"),
            PortSpec::publishes<::sm::MotionApproval>(topics::kMotionApproval, bus::QosPreset::Record, "motions waiting for the operator, and each decision"),
            PortSpec::subscribes<::sm::FrameNotice>(topics::kFrameNotice, bus::QosPreset::Telemetry, "a new frame exists: completes the motion in flight"),
            PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "the latest scan, for the keep-out check"),
            PortSpec::subscribes<::sm::PropulsionReport>(topics::kPropulsion, bus::QosPreset::Telemetry, "cw: the backend's delta-v, what each motion cost"),
            tool_port(),
        },
        {{"reset_budget", "{}", "resets the delta-v ledger to zero (a new episode)"},
         {"approve_motion", R"({"command_id": N})", "executes the motion waiting for approval"},
         {"deny_motion", R"({"command_id": N, "reason": "..."})", "refuses it; the model reads the reason"},
         {"estop", R"({"reason": "..."})", "latched emergency stop: stops the backend now, cancels the motion under way and any waiting one, refuses motion until reset"},
         {"reset_estop", "{}", "releases the e-stop"}},
        {{"observation_timeout", ::sm::Severity::SEVERITY_WARNING, "no observation newer than a motion arrived in time"},
         {"motion_resent", ::sm::Severity::SEVERITY_WARNING, "no observation half-way through observation_timeout_s: the same command (id and stamp) sent once more; the gateway forwards it only if the backend never got it"},
         {"delta_v_unknown", ::sm::Severity::SEVERITY_WARNING, "cw: no propulsion report came with a motion's observation"},
         {"approval_requested", ::sm::Severity::SEVERITY_INFO, "a motion waits for the operator"},
         {"motion_denied", ::sm::Severity::SEVERITY_WARNING, "the operator denied a motion"},
         {"approval_timeout", ::sm::Severity::SEVERITY_WARNING, "no operator decision in time: the motion was not executed (safe hold)"},
         {"estop_engaged", ::sm::Severity::SEVERITY_ERROR, "the e-stop was engaged"},
         {"estop_reset", ::sm::Severity::SEVERITY_INFO, "the e-stop was released"}},
        {{"motions_sent", "", "motions published"},
         {"motions_completed", "", "motions whose newer observation arrived"},
         {"motions_unobserved", "", "motions that timed out without one"},
         {"motions_resent", "", "motions sent once more (a gateway restarted while the command was on its way, say)"},
         {"refusals", "", "commands refused by a safety limit"},
         {"stale_observations_ignored", "", "frames not newer than the motion in flight (timed: received before its modelled end)"},
         {"tool_requests", "", "MCP requests served"},
         {"approvals", "", "motions the operator approved"},
         {"denials", "", "motions the operator denied"},
         {"approval_timeouts", "", "motions not decided in time"},
         {"estops", "", "e-stop engagements"},
         {"delta_v_used", "m or m/s", "the ledger after each change", true}},
    };
    return i;
  }

 protected:
  void on_configure() override {
    const Limits limits{params().get_double("max_translation_m"), params().get_double("max_rotation_deg"), params().get_double("keep_out_m"),
                        params().get_double("exposure_min_ev"), params().get_double("exposure_max_ev"), params().get_double("blind_step_m")};
    limits_ = std::make_unique<SafetyLimits>(limits);
    ledger_ = DeltaVLedger(params().get_string("dynamics") == "cw" ? DeltaVLedger::Unit::MetresPerSecond : DeltaVLedger::Unit::Metres,
                           params().get_double("delta_v_budget"));
    pose_change_ = advertise<::sm::PoseChange>(topics::kPoseChange);
    exposure_ = advertise<::sm::Exposure>(topics::kExposure);
    ledger_writer_ = advertise<::sm::DeltaVLedger>(topics::kDeltaVLedger);
    stop_writer_ = advertise<::sm::MotionStop>(topics::kMotionStop);
    approval_writer_ = advertise<::sm::MotionApproval>(topics::kMotionApproval);
    publish_stop(0, "control started");  // released: a late joiner learns the state
    // the arrival on this host's clock is stamped on the middleware thread, before the executor's queue
    frames_ = subscribe_direct<::sm::FrameNotice>(topics::kFrameNotice, [this](const ::sm::FrameNotice& f) {
      const auto arrived = std::chrono::steady_clock::now();
      post([this, f, arrived] { on_frame(f, arrived); });
    });
    // on the middleware thread: a translation waiting on the executor for the newest scan must see it arrive
    lidar_ = subscribe_direct<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar& l) {
      std::lock_guard<std::mutex> lock(scan_mu_);
      if (l.header().stamp_ns() < scan_stamp_ || l.header().stamp_ns() < not_before_ns_) return;
      scan_xyz_ = l.xyz();
      scan_stamp_ = l.header().stamp_ns();
      scan_cv_.notify_all();
    });
    propulsion_ = subscribe<::sm::PropulsionReport>(topics::kPropulsion, [this](const ::sm::PropulsionReport& r) { on_propulsion(r); });
    declare_tools();
    serve_tools();
    publish_ledger();
    every(std::chrono::milliseconds(100), [this] { check_timeout(); });
  }
  std::optional<CommandResult> on_command(const std::string& name, const nlohmann::json& args) override {
    if (name == "reset_budget") {
      ledger_.reset();
      publish_ledger();
      return CommandResult{true, "delta-v ledger reset"};
    }
    if (name == "estop") return engage_estop(args.value("reason", std::string()));
    if (name == "reset_estop") return reset_estop();
    if (name == "approve_motion" || name == "deny_motion") {
      if (!args.contains("command_id") || !args["command_id"].is_number_unsigned())
        return CommandResult{false, name + " needs {\"command_id\": N} (the id of the motion waiting for approval)"};
      const std::uint64_t id = args["command_id"].get<std::uint64_t>();
      if (!awaiting_ || awaiting_->cmd.command_id() != id)
        return CommandResult{false, "no motion " + std::to_string(id) + " is waiting for approval" +
                                        (awaiting_ ? " (motion " + std::to_string(awaiting_->cmd.command_id()) + " is)" : " (none is)")};
      if (name == "approve_motion") return approve();
      const std::string reason = args.value("reason", std::string());
      if (reason.empty()) return CommandResult{false, "deny_motion needs a reason (the model reads it)"};
      return deny(reason);
    }
    return std::nullopt;
  }
  // Warm episodes: a fresh ledger (the episode's dynamics and budget); scans and propulsion reports
  // of the last episode no longer count. Command ids keep counting, so no two episodes share one.
  void on_begin_episode(const nlohmann::json&, std::uint64_t not_before_ns) override {
    if (pending_) throw std::runtime_error("motion " + std::to_string(pending_->id) + " is still waiting for its observation");
    if (awaiting_) throw std::runtime_error("motion " + std::to_string(awaiting_->cmd.command_id()) + " is still waiting for the operator");
    ledger_ = DeltaVLedger(params().get_string("dynamics") == "cw" ? DeltaVLedger::Unit::MetresPerSecond : DeltaVLedger::Unit::Metres,
                           params().get_double("delta_v_budget"));
    {
      std::lock_guard<std::mutex> lock(scan_mu_);
      if (scan_stamp_ < not_before_ns) scan_xyz_.clear(), scan_stamp_ = 0;
      last_motion_stamp_ = not_before_ns;  // a translation needs a scan of the new scene
      not_before_ns_ = not_before_ns;
    }
    if (propulsion_stamp_ < not_before_ns) propulsion_used_.reset(), propulsion_stamp_ = not_before_ns;
    publish_ledger();
  }

  bool call_async(const std::string& name, const json& args, Reply reply) override {
    if (name != "set_position" && name != "set_attitude") return false;
    if (estop_) {
      count("refusals");
      reply(ToolResult::error("Refused: the operator's emergency stop is engaged (" + estop_reason_ +
                              "). No motion is executed until the operator resets it; nothing was sent. Hold and look at the next image."));
      return true;
    }
    if (pending_ || awaiting_) {
      reply(ToolResult::error("Refused: command " + std::to_string(pending_ ? pending_->id : awaiting_->cmd.command_id()) +
                              (pending_ ? " is still waiting for its observation" : " is still waiting for the operator's approval") +
                              "; wait for it before sending another motion."));
      return true;
    }
    Vec d, r;
    std::string text;
    std::optional<std::string> why;
    if (name == "set_position") d = {args["dx"].get<double>(), args["dy"].get<double>(), args["dz"].get<double>()};
    else r = {args["dpitch"].get<double>(), args["droll"].get<double>(), args["dyaw"].get<double>()};
    if (params().get_string("degrees_of_freedom") == "3") why = planar_problem(d, r);
    if (!why && name == "set_position") {
      const Scan scan = fresh_scan();
      why = limits_->check_translation(d, &scan, ledger_);
      text = fmt("Position change sent: dx=%.3fm, dy=%.3fm, dz=%.3fm", d.x, d.y, d.z);
    } else if (!why) {
      why = limits_->check_rotation(r);
      text = fmt("Attitude change sent: dpitch=%.3f°, droll=%.3f°, dyaw=%.3f°", r.x, r.y, r.z);
    }
    if (why) {
      count("refusals");
      reply(ToolResult::error(*why));
      return true;
    }
    ::sm::PoseChange c;
    c.command_id(++next_id_);
    c.dx(d.x), c.dy(d.y), c.dz(d.z);
    const double k = M_PI / 180.0;
    c.dpitch(r.x * k), c.droll(r.y * k), c.dyaw(r.z * k);
    if (needs_approval(parse_approval(params().get_string("approval")), d, r)) {
      const double timeout = params().get_double("approval_timeout_s");
      awaiting_ = Awaiting{c, d, r, std::move(reply), text,
                           std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout))};
      publish_approval(*awaiting_, "pending", "", "");
      emit_event(::sm::Severity::SEVERITY_INFO, "approval_requested",
                 "motion " + std::to_string(c.command_id()) + " (" + motion_summary(d, r) + ") waits for the operator (" + fmt("%.0f", timeout) + " s)");
      return true;
    }
    send(std::move(c), d, r, std::move(reply), std::move(text));
    return true;
  }

 private:
  // A motion that passed the safety limits and waits for the operator.
  struct Awaiting {
    ::sm::PoseChange cmd;
    Vec d, r;  // m, deg
    Reply reply;
    std::string text;
    std::chrono::steady_clock::time_point deadline;
  };

  // Publishes a motion that passed every check (and, where asked, the operator) and waits for its observation.
  void send(::sm::PoseChange c, const Vec& d, const Vec& r, Reply reply, std::string text) {
    // Nobody listening (no gateway, or discovery not complete yet): say so instead of timing out.
    if (!pose_change_->wait_for_match(1, bus::Millis(2000))) {
      reply(ToolResult::error("Not sent: no backend is subscribed to motion commands (is gateway_redis running?)."));
      return;
    }
    c.header().stamp_ns(bus::now_ns());
    if (!pose_change_->write(c)) {
      reply(ToolResult::error("the motion command could not be published; nothing was sent"));
      return;
    }
    count("motions_sent");
    last_motion_stamp_ = c.header().stamp_ns();
    Pending p{c.command_id(), c.header().stamp_ns(), std::chrono::steady_clock::now(), std::move(reply), text};
    p.cmd = c;
    p.done_by = p.sent;
    if (timed()) {
      p.done_by += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(modelled_execution_s(execution_model(), d, r.z)));
    }
    // The motion went out: a kinematic ledger counts it now (observed or not); an orbital one when
    // the backend reports what it spent.
    if (auto cost = ledger_.predicted_cost(d)) {
      ledger_.record(p.id, *cost, p.stamp_ns);
      publish_ledger();
    } else {
      p.propulsion_before = propulsion_used_;
    }
    pending_ = std::move(p);
  }

  void publish_approval(const Awaiting& a, const std::string& state, const std::string& by, const std::string& reason) {
    ::sm::MotionApproval m;
    m.command_id(a.cmd.command_id());
    m.state(state);
    m.summary(motion_summary(a.d, a.r));
    m.dx(a.cmd.dx()), m.dy(a.cmd.dy()), m.dz(a.cmd.dz());
    m.dpitch(a.cmd.dpitch()), m.droll(a.cmd.droll()), m.dyaw(a.cmd.dyaw());
    m.timeout_s(params().get_double("approval_timeout_s"));
    m.decided_by(by);
    m.reason(reason);
    approval_writer_->write(m);
  }

  std::string requester() const { return command_requester().empty() ? "an operator" : command_requester(); }

  CommandResult approve() {
    Awaiting a = std::move(*awaiting_);
    awaiting_.reset();
    count("approvals");
    publish_approval(a, "approved", requester(), "");
    const std::uint64_t id = a.cmd.command_id();
    send(std::move(a.cmd), a.d, a.r, std::move(a.reply), a.text + " (approved by " + requester() + ")");
    return CommandResult{true, "motion " + std::to_string(id) + " approved" + (pending_ && pending_->id == id ? " and sent" : ", but it could not be sent (see its result)")};
  }

  CommandResult deny(const std::string& reason) {
    Awaiting a = std::move(*awaiting_);
    awaiting_.reset();
    count("denials");
    publish_approval(a, "denied", requester(), reason);
    emit_event(::sm::Severity::SEVERITY_WARNING, "motion_denied",
               "motion " + std::to_string(a.cmd.command_id()) + " (" + motion_summary(a.d, a.r) + ") denied by " + requester() + ": " + reason);
    ToolResult r = ToolResult::error("Denied by the operator: " + reason + ". The motion (" + motion_summary(a.d, a.r) +
                                     ") was not executed; the robot has not moved. Choose another action.");
    r.structured = {{"command_id", a.cmd.command_id()}, {"sent", false}, {"denied", true}, {"reason", reason}};
    a.reply(r);
    return CommandResult{true, "motion " + std::to_string(a.cmd.command_id()) + " denied"};
  }

  void publish_stop(std::uint64_t cancelled, const std::string& reason) {
    ::sm::MotionStop m;
    m.engaged(estop_);
    m.engagements(engagements_);
    m.cancelled_command_id(cancelled);
    m.reason(reason);
    stop_writer_->write(m);
  }

  CommandResult engage_estop(const std::string& why) {
    const std::string reason = (why.empty() ? std::string("e-stop") : why) + " (" + requester() + ")";
    const bool again = estop_;
    estop_ = true;
    estop_reason_ = reason;
    ++engagements_;
    const std::uint64_t cancelled = pending_ ? pending_->id : 0;
    publish_stop(cancelled, reason);  // first: the gateway stops the backend now
    count("estops");
    if (awaiting_) {
      Awaiting a = std::move(*awaiting_);
      awaiting_.reset();
      publish_approval(a, "cancelled", "control", "e-stop: " + reason);
      ToolResult r = ToolResult::error("Cancelled: the operator engaged the emergency stop (" + reason + ") before the motion (" +
                                       motion_summary(a.d, a.r) + ") was approved; it was not executed.");
      r.structured = {{"command_id", a.cmd.command_id()}, {"sent", false}, {"estop", true}};
      a.reply(r);
    }
    if (pending_) {
      auto p = std::move(*pending_);
      pending_.reset();
      ToolResult r = ToolResult::error(p.text + " | INTERRUPTED: the operator engaged the emergency stop (" + reason +
                                       ") while it was executing; the robot was stopped part-way, so where it is now is unknown. "
                                       "Look at the next image before any other motion.");
      r.structured = {{"command_id", p.id}, {"sent", true}, {"completed", false}, {"estop", true}, {"delta_v", ledger_json()}};
      p.reply(r);
    }
    emit_event(::sm::Severity::SEVERITY_ERROR, "estop_engaged",
               "e-stop engaged: " + reason + (cancelled ? ", motion " + std::to_string(cancelled) + " interrupted" : ""));
    return CommandResult{true, again ? "e-stop already engaged (engaged again)" : "e-stop engaged" + std::string(cancelled ? ": motion " + std::to_string(cancelled) + " interrupted" : "")};
  }

  CommandResult reset_estop() {
    if (!estop_) return CommandResult{true, "the e-stop is not engaged"};
    estop_ = false;
    publish_stop(0, "reset by " + requester());
    emit_event(::sm::Severity::SEVERITY_INFO, "estop_reset", "e-stop released by " + requester());
    return CommandResult{true, "e-stop released"};
  }

  struct Pending {
    std::uint64_t id;
    std::uint64_t stamp_ns;
    std::chrono::steady_clock::time_point sent;
    Reply reply;
    std::string text;
    std::optional<double> propulsion_before;  // cw: the backend's figure when the motion was sent
    std::optional<std::pair<std::uint64_t, std::string>> frame;  // cw: the newer frame, waiting for its report
    std::chrono::steady_clock::time_point done_by = {};  // when the robot has stopped after it (timed: modelled; else: sent)
    ::sm::PoseChange cmd;  // as sent: a resend is the same sample (command id and stamp)
    bool resent = false;
  };

  // The latest scan, and whether it was taken after the last motion; waits briefly for one that was
  // (the scan of the newest frame can trail its FrameNotice).
  Scan fresh_scan() {
    std::unique_lock<std::mutex> lock(scan_mu_);
    scan_cv_.wait_for(lock, std::chrono::duration<double>(params().get_double("scan_wait_s")), [&] { return scan_stamp_ > last_motion_stamp_; });
    return Scan{scan_xyz_, scan_stamp_ > last_motion_stamp_};
  }

  json ledger_json() const {
    return {{"used", ledger_.used()}, {"unit", ledger_.unit_name()}, {"budget", ledger_.budget()}, {"motions", ledger_.motions()},
            {"last_command_id", ledger_.last_command_id()}, {"last_step", ledger_.last_step()}};
  }
  void publish_ledger() {
    ::sm::DeltaVLedger l;
    l.unit(ledger_.unit_name());
    l.used(ledger_.used());
    l.budget(ledger_.budget());
    l.motions(ledger_.motions());
    l.last_command_id(ledger_.last_command_id());
    l.last_command_stamp_ns(ledger_.last_command_stamp_ns());
    l.last_step(ledger_.last_step());
    ledger_writer_->write(l);
    telemetry("delta_v_used", ledger_.used(), ledger_.unit_name());
  }

  bool timed() const { return params().get_string("completion") == "timed"; }
  ExecutionModel execution_model() const {
    return {params().get_double("exec_linear_mps"), params().get_double("exec_angular_degps"), params().get_double("exec_settle_s"),
            params().get_double("exec_latency_s")};
  }

  // Whether a frame can be the motion's observation. capture_stamp: stamped after the command (the
  // backend's clock is ours). timed: received after the modelled end of the motion; the robot's
  // stamp is not compared with anything of ours.
  bool observes(const ::sm::FrameNotice& f, std::chrono::steady_clock::time_point arrived) const {
    if (timed()) return arrived >= pending_->done_by;
    return f.header().stamp_ns() > pending_->stamp_ns;
  }

  void on_frame(const ::sm::FrameNotice& f, std::chrono::steady_clock::time_point arrived) {
    if (!pending_ || !observes(f, arrived)) {
      if (pending_) count("stale_observations_ignored");
      return;
    }
    if (ledger_.unit() == DeltaVLedger::Unit::MetresPerSecond && !pending_->frame) {
      // the backend's delta-v comes with the same capture; complete when it is in
      pending_->frame = std::make_pair(f.header().stamp_ns(), f.name());
      if (propulsion_stamp_ >= f.header().stamp_ns()) complete();
      return;
    }
    if (!pending_->frame) pending_->frame = std::make_pair(f.header().stamp_ns(), f.name());
    complete();
  }

  void on_propulsion(const ::sm::PropulsionReport& r) {
    if (r.header().stamp_ns() < propulsion_stamp_) return;
    propulsion_stamp_ = r.header().stamp_ns();
    propulsion_used_ = r.delta_v_used_mps();
    if (pending_ && pending_->frame && propulsion_stamp_ >= pending_->frame->first) complete();
  }

  // The motion in flight has its newer observation (and, cw, its propulsion report).
  void complete() {
    auto p = std::move(*pending_);
    pending_.reset();
    if (ledger_.unit() == DeltaVLedger::Unit::MetresPerSecond) {
      const double before = p.propulsion_before.value_or(0.0);
      ledger_.record(p.id, std::max(0.0, propulsion_used_.value_or(before) - before), p.stamp_ns);
      publish_ledger();
    }
    count("motions_completed");
    p.reply(ToolResult::text(p.text + " | observation received (frame " + p.frame->second + ")",
                             {{"command_id", p.id}, {"observation_stamp_ns", p.frame->first}, {"completed", true}, {"delta_v", ledger_json()}}));
  }

  void check_timeout() {
    if (awaiting_ && std::chrono::steady_clock::now() >= awaiting_->deadline) {
      Awaiting a = std::move(*awaiting_);
      awaiting_.reset();
      count("approval_timeouts");
      const std::string t = fmt("%.0f", params().get_double("approval_timeout_s"));
      publish_approval(a, "timed_out", "control", "no decision within " + t + " s");
      emit_event(::sm::Severity::SEVERITY_WARNING, "approval_timeout",
                 "motion " + std::to_string(a.cmd.command_id()) + " not decided within " + t + " s: not executed (safe hold)");
      ToolResult r = ToolResult::error("No operator decision on the motion (" + motion_summary(a.d, a.r) + ") within " + t +
                                       " s: it was not executed and the robot holds where it is.");
      r.structured = {{"command_id", a.cmd.command_id()}, {"sent", false}, {"approval_timed_out", true}};
      a.reply(r);
    }
    if (!pending_) return;
    const auto now = std::chrono::steady_clock::now();
    const double waited = std::chrono::duration<double>(now - pending_->sent).count();
    // timed: the wait for a frame starts when the robot has stopped
    const double since_done = std::chrono::duration<double>(now - pending_->done_by).count();
    // Half-way without an observation, the command may never have reached the backend (the gateway
    // died and was restarted while it was on its way): the same sample once more. The gateway
    // forwards a command only once (its stamp is kept in Redis), so a motion is never made twice.
    // Not for a streaming robot (timed completion: the lab's AGV, a ROS 2 robot): its bridge is not
    // ours to dedupe, and a lost command there ends as unobserved, which is safe.
    if (!timed() && !pending_->resent && !pending_->frame && since_done >= params().get_double("observation_timeout_s") / 2) {
      pending_->resent = true;
      if (pose_change_->write(pending_->cmd)) {
        count("motions_resent");
        emit_event(::sm::Severity::SEVERITY_WARNING, "motion_resent",
                   "no observation of command " + std::to_string(pending_->id) + " after " + fmt("%.1f", since_done) + " s: sent once more");
      }
    }
    if (since_done < params().get_double("observation_timeout_s")) return;
    if (pending_->frame) {  // cw: the frame came but its propulsion report did not
      emit_event(::sm::Severity::SEVERITY_WARNING, "delta_v_unknown",
                 "no propulsion report with the observation of command " + std::to_string(pending_->id) + "; its delta-v is not counted");
      pending_->propulsion_before = propulsion_used_;  // counts nothing
      complete();
      return;
    }
    auto p = std::move(*pending_);
    pending_.reset();
    count("motions_unobserved");
    emit_event(::sm::Severity::SEVERITY_WARNING, "observation_timeout",
               "no observation newer than command " + std::to_string(p.id) + " after " + fmt("%.1f", waited) + " s");
    ToolResult r = ToolResult::error(p.text + " | but no observation newer than the command arrived within " + fmt("%.1f", waited) +
                                     " s: its effect is unknown; hold and check the next image.");
    r.structured = {{"command_id", p.id}, {"sent", true}, {"completed", false}, {"delta_v", ledger_json()}};
    p.reply(r);
  }

  void declare_tools() {
    tools().add({"set_position", "Translate the spacecraft",
                 "Translate the servicer in its BODY frame, metres: dx > 0 forward (along the camera boresight), dy > 0 "
                 "right, dz > 0 down (dz < 0 up). A target right of the image centre is at +y, below the centre at "
                 "+z. All three are required; use 0 for axes you do not move. The call returns once a new image taken "
                 "after the move has arrived. Limits: at most the deployment's step size, and never closer to the "
                 "surface than the keep-out distance; a refused move is not executed and the reason says what fits. "
                 "Example: dx=2.0, dy=0.0, dz=0.0 closes 2 m straight ahead.",
                 numbers_schema({{"dx", "forward (+) / back (-), m"}, {"dy", "right (+) / left (-), m"}, {"dz", "down (+) / up (-), m"}}),
                 nullptr, [](const json&) { return ToolResult::error("set_position runs asynchronously"); }});
    tools().add({"set_attitude", "Rotate the spacecraft",
                 "Rotate the servicer about its BODY axes, degrees: dyaw > 0 turns right, dpitch > 0 noses up, droll > 0 "
                 "rolls right. To bring a target that is right of the image centre to the centre, yaw right (dyaw > 0); "
                 "below the centre, pitch down (dpitch < 0). Typical steps 5-20 deg; the deployment limits each axis per "
                 "step. Returns once a new image taken after the turn has arrived.",
                 numbers_schema({{"dpitch", "nose up (+) / down (-), degrees"},
                                 {"droll", "roll right (+) / left (-), degrees"},
                                 {"dyaw", "turn right (+) / left (-), degrees"}}),
                 nullptr, [](const json&) { return ToolResult::error("set_attitude runs asynchronously"); }});
    tools().add({"set_exposure", "Set camera exposure",
                 "Set the camera's exposure compensation in EV stops (0 = nominal, +1 doubles the light, -1 halves it), "
                 "within the deployment's range (normally -3 to +3). Use it when image_bright says the target is too "
                 "dark or too bright. Some backends apply it from the next captured frame.",
                 numbers_schema({{"exposure_value", "EV stops, e.g. 1.5 or -2"}}),
                 nullptr, [this](const json& a) { return set_exposure(a["exposure_value"].get<double>()); }});
  }

  ToolResult set_exposure(double ev) {
    if (auto why = limits_->check_exposure(ev)) {
      count("refusals");
      return ToolResult::error(*why);
    }
    if (!exposure_->wait_for_match(1, bus::Millis(2000)))
      return ToolResult::error("Not sent: no backend is subscribed to exposure commands (is gateway_redis running?).");
    ::sm::Exposure e;
    e.command_id(++next_id_);
    e.exposure_ev(ev);
    if (!exposure_->write(e)) return ToolResult::error("the exposure command could not be published");
    return ToolResult::text(fmt("Exposure command sent: %.2f (applies from the next frame)", ev),
                            {{"command_id", e.command_id()}, {"exposure_value", ev}});
  }

  std::unique_ptr<SafetyLimits> limits_;
  DeltaVLedger ledger_;
  std::unique_ptr<bus::Writer<::sm::PoseChange>> pose_change_;
  std::unique_ptr<bus::Writer<::sm::Exposure>> exposure_;
  std::unique_ptr<bus::Writer<::sm::DeltaVLedger>> ledger_writer_;
  std::unique_ptr<bus::Writer<::sm::MotionStop>> stop_writer_;
  std::unique_ptr<bus::Writer<::sm::MotionApproval>> approval_writer_;
  std::optional<Awaiting> awaiting_;
  bool estop_ = false;
  std::string estop_reason_;
  std::uint32_t engagements_ = 0;
  std::optional<Pending> pending_;
  std::mutex scan_mu_;
  std::condition_variable scan_cv_;
  std::vector<float> scan_xyz_;
  std::uint64_t scan_stamp_ = 0;
  std::uint64_t last_motion_stamp_ = 0;
  std::uint64_t not_before_ns_ = 0;  // scan_mu_: warm episodes, older scans are the last episode's
  std::optional<double> propulsion_used_;
  std::uint64_t propulsion_stamp_ = 0;
  std::uint64_t next_id_ = 0;
  // last, so destroyed first: the lidar callback runs on the middleware thread and writes scan_xyz_
  // under scan_mu_ (TSan saw it write the vector while ~Control freed it)
  std::unique_ptr<bus::Reader<::sm::FrameNotice>> frames_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Reader<::sm::PropulsionReport>> propulsion_;
};
SM_REGISTER_COMPONENT(Control)

}  // namespace sm::control
