// control.Control: the motion and exposure tools, with the safety limits a deployment declares
// (src/safety_limits.hpp), and the owner of the episode's delta-v ledger. A command that breaks a
// limit is refused with a message the model can act on; it is never clipped and never sent. A
// motion reports completion only when an observation newer than the command has arrived (a small
// FrameNotice, not the frame itself; no stale frames, no fixed sleeps): stamped after it, or, for a
// streaming robot that never acknowledges (completion=timed), received after its modelled end. Every motion reply, the
// DeltaVLedger topic and the delta_v_used telemetry point carry the same ledger. The motion's
// lifecycle (approval, send, observe, resend, timeout, e-stop) is a plain state machine
// (src/motion_lifecycle.hpp); this file is its wiring: params in, DDS samples and events out.
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <variant>

#include "execution_model.hpp"
#include "motion_lifecycle.hpp"
#include "safety_limits.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/tool_backend.hpp"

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

class Control : public tools::ToolBackend, private MotionEffects {
 public:
  explicit Control(Context ctx) : ToolBackend(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "control.Control",
        "Motion and exposure tools with safety limits; completion on a newer observation; the delta-v ledger",
        {
            ParamSpec::Double("max_translation_m", 3.0, "m", "largest translation per step").range(0.01, 100),
            ParamSpec::Double("max_rotation_deg", 45.0, "deg", "largest rotation per step (the combined angle of its axes)")
                .range(0.1, 180),
            ParamSpec::Double("keep_out_m", 1.0, "m", "closest allowed distance of the camera's path to any LiDAR return").range(0, 100),
            ParamSpec::Double("blind_step_m", 0.25, "m", "longest translation allowed without a fresh LiDAR scan with returns")
                .range(0, 10),
            ParamSpec::Double("scan_wait_s", 0.5, "s", "longest wait for the scan of the newest frame before checking a translation")
                .range(0, 10),
            ParamSpec::String("protocol", "spacemind",
                              "spacemind: the limits below, the ledger Euclidean, a move over the budget refused; paper: the reference's "
                              "envelope (none: a simulator only), |dx|+|dy|+|dz| of the commands, the move sent and the episode ended "
                              "as delta_v_exceeded")
                .one_of({"paper", "spacemind"})
                .fixed(),
            ParamSpec::Bool("backend_simulated", false,
                            "the backend is a simulator (protocol=paper needs it; false: a robot or an unmarked external backend)")
                .fixed(),
            ParamSpec::Double("delta_v_budget", 0.0, "m or m/s", "the episode's delta-v budget in the ledger's unit, 0 = none")
                .range(0, 1e6),
            ParamSpec::String("dynamics", "kinematic",
                              "kinematic (ledger in m: Euclidean per translation) or cw (ledger in m/s: the backend's report)")
                .one_of({"kinematic", "cw"})
                .fixed(),
            ParamSpec::Double("exposure_min_ev", -3.0, "EV", "lowest exposure").range(-20, 0),
            ParamSpec::Double("exposure_max_ev", 3.0, "EV", "highest exposure").range(0, 20),
            ParamSpec::Double("observation_timeout_s", 10.0, "s",
                              "wait for an observation newer than a motion (timed: after its modelled end)")
                .range(0.1, 120),
            ParamSpec::String("completion", "capture_stamp",
                              "capture_stamp: a motion completes on the first frame stamped after it (a backend that captures on command, "
                              "on our clock); timed: on the first frame received after its modelled execution, on this host's clock (a "
                              "streaming robot that never acknowledges; its clock may be off)")
                .one_of({"capture_stamp", "timed"}),
            ParamSpec::String("degrees_of_freedom", "6",
                              "6, or 3 for a planar robot (dx, dy, dyaw; dz, dpitch, droll refused with a reason)")
                .one_of({"6", "3"}),
            ParamSpec::Double("exec_linear_mps", motion::kLinearMps, "m/s", "timed: the robot's forward and lateral speed").range(0.01, 20),
            ParamSpec::Double("exec_angular_degps", motion::kAngularDegps, "deg/s", "timed: the robot's yaw rate").range(0.1, 720),
            ParamSpec::Double("exec_settle_s", motion::kSettleS, "s", "timed: stop and settle after each leg of a motion").range(0, 10),
            ParamSpec::Double("exec_latency_s", 0.1, "s", "timed: from sending a motion to the robot moving (say more, never less)")
                .range(0, 10),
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
            PortSpec::publishes<::sm::PoseChange>(topics::kPoseChange, bus::QosPreset::Command,
                                                  "motion commands (body frame, m and rad, command id)"),
            PortSpec::publishes<::sm::Exposure>(topics::kExposure, bus::QosPreset::Command, "exposure commands (EV)"),
            PortSpec::publishes<::sm::DeltaVLedger>(topics::kDeltaVLedger, bus::QosPreset::State,
                                                    "the delta-v ledger after every change (late joiners get the last)"),
            PortSpec::publishes<::sm::MotionStop>(topics::kMotionStop, bus::QosPreset::State,
                                                  "the latched e-stop: engaged at once to the gateway, which stops the backend"),
            PortSpec::publishes<::sm::MotionApproval>(topics::kMotionApproval, bus::QosPreset::Record,
                                                      "motions waiting for the operator, and each decision"),
            PortSpec::subscribes<::sm::FrameNotice>(topics::kFrameNotice, bus::QosPreset::Telemetry,
                                                    "a new frame exists: completes the motion in flight"),
            PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "the latest scan, for the keep-out check"),
            PortSpec::subscribes<::sm::PropulsionReport>(topics::kPropulsion, bus::QosPreset::Telemetry,
                                                         "cw: the backend's delta-v, what each motion cost"),
            tool_port(),
        },
        {{"reset_budget", "{}", "resets the delta-v ledger to zero (a new episode)"},
         {"approve_motion", R"({"command_id": N})", "executes the motion waiting for approval"},
         {"deny_motion", R"({"command_id": N, "reason": "..."})", "refuses it; the model reads the reason"},
         {"estop", R"({"reason": "..."})",
          "latched emergency stop: stops the backend now, cancels the motion under way and any waiting one, refuses motion until reset"},
         {"reset_estop", "{}", "releases the e-stop"}},
        {{"observation_timeout", ::sm::Severity::SEVERITY_WARNING, "no observation newer than a motion arrived in time"},
         {"motion_resent", ::sm::Severity::SEVERITY_WARNING,
          "no observation half-way through observation_timeout_s: the same command (id and stamp) sent once more; the gateway forwards it "
          "only if the backend never got it"},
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
        {roles::kCommandsMotion},
    };
    return i;
  }

 protected:
  void on_configure() override {
    Limits limits{params().get_double("max_translation_m"), params().get_double("max_rotation_deg"), params().get_double("keep_out_m"),
                  params().get_double("exposure_min_ev"),   params().get_double("exposure_max_ev"),  params().get_double("blind_step_m")};
    limits.budget_refuses = !paper();
    limits.reference_envelope = paper();
    if (paper()) {  // the reference's envelope is none: a simulator only, never a robot (fails closed)
      std::string robot;
      if (!params().get_bool("backend_simulated"))
        robot = "backend_simulated is false (a robot, or an external backend not marked as a simulator)";
      if (params().get_string("completion") == "timed") robot = "completion=timed (a streaming robot)";
      if (params().get_string("approval") != "none")
        robot = "approval=" + params().get_string("approval") + " (an operator in the loop: a robot)";
      if (!robot.empty())
        throw std::runtime_error("protocol=paper flies the reference's motion envelope (no step limit, no keep-out), refused here: " +
                                 robot + "; fly the paper's protocol on a simulator, or protocol=spacemind");
    }
    limits_ = std::make_unique<SafetyLimits>(limits);
    motion_ = std::make_unique<MotionLifecycle>(lifecycle_config(), fresh_ledger(), static_cast<MotionEffects&>(*this));
    pose_change_ = advertise<::sm::PoseChange>(topics::kPoseChange);
    exposure_ = advertise<::sm::Exposure>(topics::kExposure);
    ledger_writer_ = advertise<::sm::DeltaVLedger>(topics::kDeltaVLedger);
    stop_writer_ = advertise<::sm::MotionStop>(topics::kMotionStop);
    approval_writer_ = advertise<::sm::MotionApproval>(topics::kMotionApproval);
    stop(false, 0, 0, "control started");  // released: a late joiner learns the state
    // the arrival on this host's clock is stamped on the middleware thread, before the executor's queue
    frames_ = subscribe_direct<::sm::FrameNotice>(topics::kFrameNotice, [this](const ::sm::FrameNotice& f) {
      const auto arrived = std::chrono::steady_clock::now();
      post([this, f, arrived] { motion_->frame(f.header().stamp_ns(), f.name(), arrived); });
    });
    // on the middleware thread: a translation waiting on the executor for the newest scan must see it arrive
    lidar_ = subscribe_direct<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar& l) {
      std::lock_guard<std::mutex> lock(scan_mu_);
      if (l.header().stamp_ns() < scan_stamp_ || l.header().stamp_ns() < not_before_ns_) return;
      scan_xyz_ = l.xyz();
      scan_stamp_ = l.header().stamp_ns();
      scan_cv_.notify_all();
    });
    propulsion_ = subscribe<::sm::PropulsionReport>(
        topics::kPropulsion, [this](const ::sm::PropulsionReport& r) { motion_->propulsion(r.header().stamp_ns(), r.delta_v_used_mps()); });
    declare_tools();
    serve_tools();
    ledger(motion_->ledger());
    every(std::chrono::milliseconds(100), [this] { motion_->tick(Clock::now()); });
  }
  void on_param_changed(const std::string&) override {
    if (motion_) motion_->set_config(lifecycle_config());
  }
  std::optional<CommandResult> on_command(const std::string& name, const nlohmann::json& args) override {
    if (name == "reset_budget") {
      motion_->reset_ledger();
      return CommandResult{true, "delta-v ledger reset"};
    }
    if (name == "estop") {
      const std::string why = args.value("reason", std::string());
      return result(motion_->engage_estop((why.empty() ? std::string("e-stop") : why) + " (" + requester() + ")"));
    }
    if (name == "reset_estop") return result(motion_->reset_estop(requester()));
    if (name == "approve_motion" || name == "deny_motion") {
      if (!args.contains("command_id") || !args["command_id"].is_number_unsigned())
        return CommandResult{false, name + " needs {\"command_id\": N} (the id of the motion waiting for approval)"};
      const std::uint64_t id = args["command_id"].get<std::uint64_t>();
      if (name == "approve_motion") return result(motion_->approve(id, requester(), Clock::now()));
      return result(motion_->deny(id, requester(), args.value("reason", std::string())));
    }
    return std::nullopt;
  }
  // Warm episodes: a fresh ledger (the episode's dynamics and budget); scans and propulsion reports
  // of the last episode no longer count. Command ids keep counting, so no two episodes share one.
  void on_begin_episode(const nlohmann::json&, std::uint64_t not_before_ns) override {
    motion_->begin_episode(fresh_ledger(), not_before_ns);  // throws while a motion is in flight or waiting
    std::lock_guard<std::mutex> lock(scan_mu_);
    if (scan_stamp_ < not_before_ns) scan_xyz_.clear(), scan_stamp_ = 0;
    last_motion_stamp_ = not_before_ns;  // a translation needs a scan of the new scene
    not_before_ns_ = not_before_ns;
  }

  bool call_async(const std::string& name, const json& args, Reply reply) override {
    if (name == "set_exposure") return set_exposure_async(args["exposure_value"].get<double>(), std::move(reply));
    if (name != "set_position" && name != "set_attitude") return false;
    if (auto why = motion_->refusal()) {
      reply(ToolResult::error(*why));
      return true;
    }
    Motion m;
    std::optional<std::string> why;
    if (name == "set_position")
      m.d = {args["dx"].get<double>(), args["dy"].get<double>(), args["dz"].get<double>()};
    else
      m.r = {args["dpitch"].get<double>(), args["droll"].get<double>(), args["dyaw"].get<double>()};
    if (params().get_string("degrees_of_freedom") == "3") why = planar_problem(m.d, m.r);
    if (!why && name == "set_position") {
      const Scan scan = fresh_scan();
      why = limits_->check_translation(m.d, &scan, motion_->ledger());
      m.text = fmt("Position change sent: dx=%.3fm, dy=%.3fm, dz=%.3fm", m.d.x, m.d.y, m.d.z);
    } else if (!why) {
      why = limits_->check_rotation(m.r);
      m.text = fmt("Attitude change sent: dpitch=%.3f°, droll=%.3f°, dyaw=%.3f°", m.r.x, m.r.y, m.r.z);
    }
    if (why) {
      count("refusals");
      reply(ToolResult::error(*why));
      return true;
    }
    m.id = ++next_id_;
    motion_->request(std::move(m), std::move(reply), Clock::now());
    return true;
  }

 private:
  static CommandResult result(const Outcome& o) { return CommandResult{o.ok, o.message}; }
  std::string requester() const { return command_requester().empty() ? "an operator" : command_requester(); }

  DeltaVLedger fresh_ledger() const {
    return DeltaVLedger(params().get_string("dynamics") == "cw" ? DeltaVLedger::Unit::MetresPerSecond : DeltaVLedger::Unit::Metres,
                        params().get_double("delta_v_budget"), paper() ? DeltaVLedger::Metric::L1 : DeltaVLedger::Metric::Euclidean);
  }
  // the paper's protocol: the reference's delta-v proxy, checked after the move (libs/protocol)
  bool paper() const { return params().get_string("protocol") == "paper"; }
  LifecycleConfig lifecycle_config() const {
    LifecycleConfig c;
    c.timed = params().get_string("completion") == "timed";
    c.model = {{params().get_double("exec_linear_mps"), params().get_double("exec_angular_degps"), params().get_double("exec_settle_s")},
               params().get_double("exec_latency_s")};
    c.approval = parse_approval(params().get_string("approval"));
    c.approval_timeout_s = params().get_double("approval_timeout_s");
    c.observation_timeout_s = params().get_double("observation_timeout_s");
    return c;
  }

  // ---------------------------------------------------------------- MotionEffects (on the executor)
  ::sm::PoseChange sample(const Motion& m) const {
    ::sm::PoseChange c;
    c.command_id(m.id);
    c.dx(m.d.x), c.dy(m.d.y), c.dz(m.d.z);
    const double k = M_PI / 180.0;
    c.dpitch(m.r.x * k), c.droll(m.r.y * k), c.dyaw(m.r.z * k);
    return c;
  }
  std::variant<std::uint64_t, std::string> publish(const Motion& m) override {
    // Nobody listening (no gateway, or discovery not complete yet): say so instead of timing out.
    if (!pose_change_->wait_for_match(1, bus::Millis(2000)))
      return std::string("Not sent: no backend is subscribed to motion commands (is gateway_redis running?).");
    ::sm::PoseChange c = sample(m);
    c.header().stamp_ns(bus::now_ns());
    if (!pose_change_->write(c)) return std::string("the motion command could not be published; nothing was sent");
    {
      std::lock_guard<std::mutex> lock(scan_mu_);
      last_motion_stamp_ = c.header().stamp_ns();
    }
    last_sent_ = c;
    return c.header().stamp_ns();
  }
  bool republish(const Motion& m) override {  // the same sample: command id and stamp
    return last_sent_ && last_sent_->command_id() == m.id && pose_change_->write(*last_sent_);
  }
  void approval(const Motion& a, const std::string& state, const std::string& by, const std::string& reason) override {
    const ::sm::PoseChange c = sample(a);
    ::sm::MotionApproval m;
    m.command_id(a.id);
    m.state(state);
    m.summary(motion_summary(a.d, a.r));
    m.dx(c.dx()), m.dy(c.dy()), m.dz(c.dz());
    m.dpitch(c.dpitch()), m.droll(c.droll()), m.dyaw(c.dyaw());
    m.timeout_s(params().get_double("approval_timeout_s"));
    m.decided_by(by);
    m.reason(reason);
    approval_writer_->write(m);
  }
  void stop(bool engaged, std::uint32_t engagements, std::uint64_t cancelled, const std::string& reason) override {
    ::sm::MotionStop m;
    m.engaged(engaged);
    m.engagements(engagements);
    m.cancelled_command_id(cancelled);
    m.reason(reason);
    stop_writer_->write(m);
  }
  void ledger(const DeltaVLedger& l) override {
    ::sm::DeltaVLedger m;
    m.unit(l.unit_name());
    m.used(l.used());
    m.budget(l.budget());
    m.motions(l.motions());
    m.last_command_id(l.last_command_id());
    m.last_command_stamp_ns(l.last_command_stamp_ns());
    m.last_step(l.last_step());
    ledger_writer_->write(m);
    telemetry("delta_v_used", l.used(), l.unit_name());
  }
  void event(Level level, const std::string& name, const std::string& text) override {
    emit_event(level == Level::Error     ? ::sm::Severity::SEVERITY_ERROR
               : level == Level::Warning ? ::sm::Severity::SEVERITY_WARNING
                                         : ::sm::Severity::SEVERITY_INFO,
               name, text);
  }
  void count(const std::string& counter) override { Component::count(counter); }

  // The latest scan, and whether it was taken after the last motion; waits briefly for one that was
  // (the scan of the newest frame can trail its FrameNotice).
  Scan fresh_scan() {
    std::unique_lock<std::mutex> lock(scan_mu_);
    scan_cv_.wait_for(lock, std::chrono::duration<double>(params().get_double("scan_wait_s")),
                      [&] { return scan_stamp_ > last_motion_stamp_; });
    return Scan{scan_xyz_, scan_stamp_ > last_motion_stamp_};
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
                 "dark or too bright. Returns with a new image taken at the new exposure.",
                 numbers_schema({{"exposure_value", "EV stops, e.g. 1.5 or -2"}}), nullptr,
                 [](const json&) { return ToolResult::error("set_exposure runs asynchronously"); }});
  }

  // The exposure, then the frame that shows it: a backend that captures on command (AirSim, sm-sim's
  // default; completion=capture_stamp) takes a picture only after a motion, so a zero motion asks
  // for one (the contract's only capture request; the reference's host sends the same) and the
  // result comes with that frame, as a motion's does. A streaming backend (completion=timed) shows it
  // in its next frame, which the agent waits for.
  bool set_exposure_async(double ev, Reply reply) {
    if (auto why = limits_->check_exposure(ev)) {
      count("refusals");
      reply(ToolResult::error(*why));
      return true;
    }
    if (!exposure_->wait_for_match(1, bus::Millis(2000))) {
      reply(ToolResult::error("Not sent: no backend is subscribed to exposure commands (is gateway_redis running?)."));
      return true;
    }
    ::sm::Exposure e;
    e.command_id(++next_id_);
    e.exposure_ev(ev);
    if (!exposure_->write(e)) {
      reply(ToolResult::error("the exposure command could not be published"));
      return true;
    }
    if (params().get_string("completion") != "capture_stamp" || motion_->refusal()) {
      reply(ToolResult::text(fmt("Exposure command sent: %.2f (applies from the next frame)", ev),
                             {{"command_id", e.command_id()}, {"exposure_value", ev}}));
      return true;
    }
    Motion m;  // zero: a capture request
    m.id = ++next_id_;
    m.text = fmt("Exposure command sent: %.2f; a frame was taken to show it", ev);
    motion_->request(std::move(m), std::move(reply), Clock::now());
    return true;
  }

  std::unique_ptr<SafetyLimits> limits_;
  std::unique_ptr<bus::Writer<::sm::PoseChange>> pose_change_;
  std::unique_ptr<bus::Writer<::sm::Exposure>> exposure_;
  std::unique_ptr<bus::Writer<::sm::DeltaVLedger>> ledger_writer_;
  std::unique_ptr<bus::Writer<::sm::MotionStop>> stop_writer_;
  std::unique_ptr<bus::Writer<::sm::MotionApproval>> approval_writer_;
  std::optional<::sm::PoseChange> last_sent_;  // the motion in flight as published: a resend is this sample
  std::unique_ptr<MotionLifecycle> motion_;    // after the writers its effects use, before the readers that feed it
  std::mutex scan_mu_;
  std::condition_variable scan_cv_;
  std::vector<float> scan_xyz_;
  std::uint64_t scan_stamp_ = 0;
  std::uint64_t last_motion_stamp_ = 0;
  std::uint64_t not_before_ns_ = 0;  // scan_mu_: warm episodes, older scans are the last episode's
  std::uint64_t next_id_ = 0;
  // last, so destroyed first: the lidar callback runs on the middleware thread and writes scan_xyz_
  // under scan_mu_ (TSan saw it write the vector while ~Control freed it)
  std::unique_ptr<bus::Reader<::sm::FrameNotice>> frames_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Reader<::sm::PropulsionReport>> propulsion_;
};
SM_REGISTER_COMPONENT(Control)

}  // namespace sm::control
