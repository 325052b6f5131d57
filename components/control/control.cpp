// control.Control: the motion and exposure tools, with the safety limits a deployment declares.
// A command that breaks a limit is refused with a message the model can act on; it is never clipped
// and never sent. A motion reports completion only when an observation newer than the command has
// arrived (no stale frames, no fixed sleeps).
#include <cmath>
#include <cstdio>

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
json number_arg(const char* description) { return {{"type", "number"}, {"description", description}}; }
}  // namespace

class Control : public tools::ToolBackend {
 public:
  explicit Control(Context ctx) : ToolBackend(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "control.Control",
        "Motion and exposure tools with safety limits; completion on a newer observation",
        {
            ParamSpec::Double("max_translation_m", 3.0, "m", "largest translation per step").range(0.01, 100),
            ParamSpec::Double("max_rotation_deg", 45.0, "deg", "largest rotation about any axis per step").range(0.1, 180),
            ParamSpec::Double("keep_out_m", 1.0, "m", "closest allowed distance to the target surface (LiDAR)").range(0, 100),
            ParamSpec::Double("delta_v_budget_m", 0.0, "m", "total translation allowed in an episode, 0 = no budget").range(0, 1e6),
            ParamSpec::Double("exposure_min_ev", -3.0, "EV", "lowest exposure").range(-20, 0),
            ParamSpec::Double("exposure_max_ev", 3.0, "EV", "highest exposure").range(0, 20),
            ParamSpec::Double("observation_timeout_s", 10.0, "s", "wait for an observation newer than a motion").range(0.1, 120),
        }};
    return i;
  }

 protected:
  void on_configure() override {
    pose_change_ = advertise<::sm::PoseChange>(topics::kPoseChange, bus::QosPreset::Command);
    exposure_ = advertise<::sm::Exposure>(topics::kExposure, bus::QosPreset::Command);
    images_ = subscribe<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, [this](const ::sm::Image& img) { on_image(img); });
    lidar_ = subscribe<::sm::Lidar>(topics::kLidar, bus::QosPreset::Sensor, [this](const ::sm::Lidar& l) { on_lidar(l); });
    declare_tools();
    serve_tools();
    every(std::chrono::milliseconds(100), [this] { check_timeout(); });
  }
  std::optional<CommandResult> on_command(const std::string& name, const nlohmann::json&) override {
    if (name == "reset_budget") {
      used_m_ = 0;
      return CommandResult{true, "delta-v budget reset"};
    }
    return std::nullopt;
  }

  bool call_async(const std::string& name, const json& args, Reply reply) override {
    if (name != "set_position" && name != "set_attitude") return false;
    if (pending_) {
      reply(ToolResult::error("Refused: command " + std::to_string(pending_->id) +
                              " is still waiting for its observation; wait for it before sending another motion."));
      return true;
    }
    Vec d{0, 0, 0}, r{0, 0, 0};
    std::string text;
    if (name == "set_position") {
      d = {args["dx"].get<double>(), args["dy"].get<double>(), args["dz"].get<double>()};
      if (auto why = check_translation(d)) return count("refusals"), reply(ToolResult::error(*why)), true;
      text = fmt("Position change sent: dx=%.3fm, dy=%.3fm, dz=%.3fm", d.x, d.y, d.z);
    } else {
      r = {args["dpitch"].get<double>(), args["droll"].get<double>(), args["dyaw"].get<double>()};
      const double lim = params().get_double("max_rotation_deg");
      for (double a : {r.x, r.y, r.z})
        if (std::abs(a) > lim) {
          count("refusals");
          reply(ToolResult::error(fmt("Refused: a rotation of %.1f deg exceeds the %.1f deg limit per step about each axis; "
                                      "turn in smaller steps.", a, lim)));
          return true;
        }
      text = fmt("Attitude change sent: dpitch=%.3f°, droll=%.3f°, dyaw=%.3f°", r.x, r.y, r.z);
    }
    ::sm::PoseChange c;
    c.command_id(++next_id_);
    c.dx(d.x), c.dy(d.y), c.dz(d.z);
    const double k = M_PI / 180.0;
    c.dpitch(r.x * k), c.droll(r.y * k), c.dyaw(r.z * k);
    // Nobody listening (no gateway, or discovery not complete yet): say so instead of timing out.
    if (!pose_change_->wait_for_match(1, bus::Millis(2000))) {
      reply(ToolResult::error("Not sent: no backend is subscribed to motion commands (is gateway_redis running?)."));
      return true;
    }
    c.header().stamp_ns(bus::now_ns());
    if (!pose_change_->write(c)) {
      reply(ToolResult::error("the motion command could not be published; nothing was sent"));
      return true;
    }
    used_m_ += std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    count("motions_sent");
    pending_ = Pending{c.command_id(), c.header().stamp_ns(), std::chrono::steady_clock::now(), std::move(reply), text};
    return true;
  }

 private:
  struct Vec {
    double x, y, z;
  };
  struct Pending {
    std::uint64_t id;
    std::uint64_t stamp_ns;
    std::chrono::steady_clock::time_point sent;
    Reply reply;
    std::string text;
  };

  std::optional<std::string> check_translation(const Vec& d) {
    const double norm = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    const double max_t = params().get_double("max_translation_m");
    if (norm > max_t)
      return fmt("Refused: a translation of %.2f m exceeds the %.2f m limit per step; split it into moves of at most "
                 "%.2f m.", norm, max_t, max_t);
    if (nearest_) {
      // Distance from the camera's new position to the nearest surface point seen by the LiDAR.
      const Vec& p = *nearest_;
      const double after = std::sqrt((p.x - d.x) * (p.x - d.x) + (p.y - d.y) * (p.y - d.y) + (p.z - d.z) * (p.z - d.z));
      const double keep = params().get_double("keep_out_m");
      const double now = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
      if (after < keep && after < now)
        return fmt("Refused: this move would leave %.2f m to the nearest surface (LiDAR now %.2f m), inside the %.2f m "
                   "keep-out; move less towards the target.", after, now, keep);
    }
    const double budget = params().get_double("delta_v_budget_m");
    if (budget > 0 && used_m_ + norm > budget)
      return fmt("Refused: this %.2f m move would exceed the translation budget (%.2f of %.2f m used); finish with "
                 "what remains or terminate.", norm, used_m_, budget);
    return std::nullopt;
  }

  void on_image(const ::sm::Image& img) {
    if (!pending_ || img.header().stamp_ns() <= pending_->stamp_ns) {
      if (pending_) count("stale_observations_ignored");
      return;
    }
    auto p = std::move(*pending_);
    pending_.reset();
    count("motions_completed");
    p.reply(ToolResult::text(p.text + " | observation received (frame " + img.name() + ")",
                             {{"command_id", p.id}, {"observation_stamp_ns", img.header().stamp_ns()}, {"completed", true}}));
  }

  void on_lidar(const ::sm::Lidar& l) {
    nearest_.reset();
    double best = 1e18;
    for (std::size_t i = 0; i + 2 < l.xyz().size(); i += 3) {
      const double x = l.xyz()[i], y = l.xyz()[i + 1], z = l.xyz()[i + 2];
      const double r = x * x + y * y + z * z;
      if (r < best) best = r, nearest_ = Vec{x, y, z};
    }
  }

  void check_timeout() {
    if (!pending_) return;
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - pending_->sent).count();
    if (waited < params().get_double("observation_timeout_s")) return;
    auto p = std::move(*pending_);
    pending_.reset();
    count("motions_unobserved");
    emit_event(::sm::Severity::SEVERITY_WARNING, "observation_timeout",
               "no observation newer than command " + std::to_string(p.id) + " after " + fmt("%.1f", waited) + " s");
    ToolResult r = ToolResult::error(p.text + " | but no observation newer than the command arrived within " + fmt("%.1f", waited) +
                                     " s: its effect is unknown; hold and check the next image.");
    r.structured = {{"command_id", p.id}, {"sent", true}, {"completed", false}};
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
                 {{"type", "object"},
                  {"properties", {{"dx", number_arg("forward (+) / back (-), m")},
                                  {"dy", number_arg("right (+) / left (-), m")},
                                  {"dz", number_arg("down (+) / up (-), m")}}},
                  {"required", {"dx", "dy", "dz"}},
                  {"additionalProperties", false}},
                 nullptr, [](const json&) { return ToolResult::error("set_position runs asynchronously"); }});
    tools().add({"set_attitude", "Rotate the spacecraft",
                 "Rotate the servicer about its BODY axes, degrees: dyaw > 0 turns right, dpitch > 0 noses up, droll > 0 "
                 "rolls right. To bring a target that is right of the image centre to the centre, yaw right (dyaw > 0); "
                 "below the centre, pitch down (dpitch < 0). Typical steps 5-20 deg; the deployment limits each axis per "
                 "step. Returns once a new image taken after the turn has arrived.",
                 {{"type", "object"},
                  {"properties", {{"dpitch", number_arg("nose up (+) / down (-), degrees")},
                                  {"droll", number_arg("roll right (+) / left (-), degrees")},
                                  {"dyaw", number_arg("turn right (+) / left (-), degrees")}}},
                  {"required", {"dpitch", "droll", "dyaw"}},
                  {"additionalProperties", false}},
                 nullptr, [](const json&) { return ToolResult::error("set_attitude runs asynchronously"); }});
    tools().add({"set_exposure", "Set camera exposure",
                 "Set the camera's exposure compensation in EV stops (0 = nominal, +1 doubles the light, -1 halves it), "
                 "within the deployment's range (normally -3 to +3). Use it when image_bright says the target is too "
                 "dark or too bright. Some backends apply it from the next captured frame.",
                 {{"type", "object"},
                  {"properties", {{"exposure_value", number_arg("EV stops, e.g. 1.5 or -2")}}},
                  {"required", {"exposure_value"}},
                  {"additionalProperties", false}},
                 nullptr, [this](const json& a) { return set_exposure(a["exposure_value"].get<double>()); }});
  }

  ToolResult set_exposure(double ev) {
    const double lo = params().get_double("exposure_min_ev"), hi = params().get_double("exposure_max_ev");
    if (ev < lo || ev > hi) {
      count("refusals");
      return ToolResult::error(fmt("Refused: exposure %.2f EV is outside %.1f..%.1f EV.", ev, lo, hi));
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

  std::unique_ptr<bus::Writer<::sm::PoseChange>> pose_change_;
  std::unique_ptr<bus::Writer<::sm::Exposure>> exposure_;
  std::unique_ptr<bus::Reader<::sm::Image>> images_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::optional<Pending> pending_;
  std::optional<Vec> nearest_;
  std::uint64_t next_id_ = 0;
  double used_m_ = 0;
};
SM_REGISTER_COMPONENT(Control)

}  // namespace sm::control
