// sm-sim: the embedded simulator, a backend like UE5/AirSim, the Three.js environment or the lab
// robot: it connects to Redis, listens on topic.pose_change / topic.pose / topic.exposure, and
// publishes captures on topic.img and the latest_* keys, with the capture semantics of the chosen
// flavour:
//   airsim  - a capture after every pose / pose_change (a zero pose_change = "capture now");
//             exposure changes take effect at the next capture
//   threejs - also after exposure changes and periodically (--publish-hz, default 2)
//   agv     - continuous camera stream (--publish-hz, default 10), 3-DoF open-loop timed motion (dx,
//             then dy, then dyaw, at --agv-linear-mps 0.3 and --agv-angular-degps 16, --agv-settle-s
//             0.2 after each leg, starting --command-latency-s after the command), optional key
//             prefix, no segmentation, never an acknowledgement, and the LaserScan in REP-103 (y
//             left) as the lab robot's bridge writes it (--lidar-frame body|rep103 overrides)
//   --clock-offset-s S: the backend's clock runs S seconds off ours (every stamp it writes), as a
//             lab robot's may
//   agv rehearsal: --agv-accel-mps2 / --agv-angular-accel-degps2 (acceleration limits: the wheels
//             ramp up and down, so a short timed leg falls short), --agv-drift-pct (each leg's
//             odometry error, 1 sigma) and --agv-heading-drift-deg-per-m (yaw creep while driving),
//             and the e-stop input topic.stop (SpaceMind's extension): the robot brakes at once,
//             drops every queued leg and ignores motion until released
// Its options are declared once, typed (scene.cpp); `sm-sim --help` lists them.
#include <signal.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <optional>
#include <random>
#include <thread>

#include "agv_drive.hpp"
#include "scene.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/motion/legs.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"
#include "spacemind/sim/simulator.hpp"

using namespace sm::sim;
namespace motion = sm::motion;
namespace codec = sm::codec;
namespace ct = sm::contract;
using Clock = std::chrono::steady_clock;
using namespace sm::sim_main;

namespace {
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

class SimProcess {
 public:
  SimProcess(const Args& a, Scene scene)
      : args_(a), prefix_(a.get("key-prefix")), agv_(static_cast<std::mt19937::result_type>(a.number("seed", 42))) {
    redis_.host = a.get("redis-host", "127.0.0.1");
    redis_.port = static_cast<int>(a.number("redis-port", 6379));
    redis_.db = static_cast<int>(a.number("redis-db", 0));
    std::string perr;
    auto password = sm::redis::read_password(a.get("redis-password-file"), a.get("redis-password-env"), &perr);
    if (!password) throw std::runtime_error(perr);
    redis_.password = *password;
    flavour_ = scene.cfg.flavour;
    publish_hz_ = a.number("publish-hz", flavour_ == "agv" ? 10 : 2);
    // the frame latest_lidar_data is written in: the lab robot's bridge writes REP-103 (y left)
    const std::string frame = a.get("lidar-frame", flavour_ == "agv" ? "rep103" : "body");
    const auto parsed_frame = ct::parse_lidar_frame(frame);
    if (!parsed_frame) throw std::runtime_error("--lidar-frame must be body or rep103, got '" + frame + "'");
    lidar_frame_ = *parsed_frame;
    max_seconds_ = a.number("max-seconds", 0);
    clock_offset_ns_ = static_cast<std::int64_t>(a.number("clock-offset-s", 0) * 1e9);
    truth_log_ = open_truth_log(a);
    if (a.get("truth-fields", "full") != "full" && a.get("truth-fields", "full") != "contract")
      throw std::runtime_error("--truth-fields must be full or contract");
    sim_ = std::make_unique<Simulator>(scene.model, std::move(scene.cfg));  // it keeps its own copy of the model
  }

  int run() {
    auto start = Clock::now();
    bool first = true;
    auto next_periodic = Clock::now();
    while (!g_stop) {
      if (max_seconds_ > 0 && std::chrono::duration<double>(Clock::now() - start).count() > max_seconds_) break;
      if (!ensure_connected()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(300));  // reconnect back-off
        continue;
      }
      if (first) {
        first = false;
        log("I", "ready: " + sim_->config().satellite + ", flavour " + flavour_ + ", camera " +
                     std::to_string(sim_->config().camera.width) + "x" + std::to_string(sim_->config().camera.height) + " (conditions " +
                     sim_->config().condition_set + ", exposure " + std::to_string(sim_->config().initial_exposure) + " EV)");
        if (args_.has("capture-on-start") || flavour_ != "airsim") publish_capture();
        next_periodic = Clock::now();
      }
      const bool periodic = flavour_ != "airsim" && publish_hz_ > 0;
      int wait_ms = 200;
      if (periodic) {
        auto until = std::chrono::duration_cast<std::chrono::milliseconds>(next_periodic - Clock::now()).count();
        wait_ms = static_cast<int>(std::clamp<long long>(until, 0, 200));
      }
      std::vector<sm::redis::Message> msgs;
      std::string err;
      if (!sub_.read_messages(&msgs, wait_ms, &err)) {
        log("W", "Redis subscription lost: " + err);
        cmd_.close();
        continue;
      }
      bool capture = false;
      for (const auto& m : msgs) capture = handle(m) || capture;
      if (periodic && Clock::now() >= next_periodic) {
        const double dt = 1.0 / publish_hz_;
        next_periodic += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(dt));
        if (next_periodic < Clock::now()) next_periodic = Clock::now();
        if (flavour_ == "agv")
          step_agv();
        else
          sim_->advance(dt);
        capture = true;
      }
      if (capture) publish_capture();
    }
    log("I", "stopped after " + std::to_string(captures_) + " capture(s)");
    return 0;
  }

 private:
  bool ensure_connected() {
    if (cmd_.connected() && sub_.connected()) return true;
    std::string err;
    if (!cmd_.connect(redis_, &err) || !sub_.connect(redis_, &err) ||
        !sub_.subscribe({ct::kPoseChangeChannel, ct::kPoseChannel, ct::kExposureChannel, ct::kSceneResetChannel, ct::kStopChannel}, &err)) {
      if (!warned_) log("W", "cannot reach Redis at " + redis_.host + ":" + std::to_string(redis_.port) + ": " + err);
      warned_ = true;
      cmd_.close();
      sub_.close();
      return false;
    }
    warned_ = false;
    // Stale keys from an earlier run must not look like fresh sensor data.
    if (!connected_once_)
      cmd_.command({"DEL", key(ct::kImageKey), key(ct::kSegmentationKey), key(ct::kLidarKey), key(ct::kPoseTruthKey)}, &err);
    connected_once_ = true;
    log("I", "connected to Redis " + redis_.host + ":" + std::to_string(redis_.port));
    return true;
  }

  std::string key(const char* k) const { return prefix_ + k; }

  // Returns true when the message calls for a capture now.
  bool handle(const sm::redis::Message& m) {
    std::string err;
    if (m.channel == ct::kSceneResetChannel) return reset_scene(m);
    if (m.channel == ct::kStopChannel) return on_stop(m);
    if (m.channel == ct::kPoseChangeChannel) {
      auto c = ct::parse_pose_change(m.payload, &err);
      if (!c) return reject(m, err);
      if (auto why = non_physical({c->dx, c->dy, c->dz}, kMaxTranslationM, {c->dpitch, c->droll, c->dyaw}, kMaxRotationRad))
        return reject(m, *why);
      if (flavour_ == "agv") {
        if (estopped_) {
          log("W", "agv: e-stop engaged, motion ignored until it is released");
          audit("pose_change_ignored_estop", {c->dx, c->dy, c->dz}, {c->dpitch, c->droll, c->dyaw});
          return false;
        }
        queue_agv(*c);
        return false;
      }
      sim_->pose_change(Vec3(c->dx, c->dy, c->dz), Euler{c->dpitch, c->droll, c->dyaw});
      audit("pose_change", {c->dx, c->dy, c->dz}, {c->dpitch, c->droll, c->dyaw}, c->timestamp);
      return true;
    }
    if (m.channel == ct::kPoseChannel) {
      if (flavour_ == "agv") return false;  // the lab robot has no absolute pose command
      auto p = ct::parse_pose(m.payload, &err);
      if (!p) return reject(m, err);
      if (auto why = non_physical({p->x.value_or(0), p->y.value_or(0), p->z.value_or(0)}, kMaxPositionM,
                                  {p->pitch.value_or(0), p->roll.value_or(0), p->yaw.value_or(0)}, kMaxRotationRad))
        return reject(m, *why);
      sim_->set_pose(p->x, p->y, p->z, p->pitch, p->roll, p->yaw);
      audit("pose", {p->x.value_or(NAN), p->y.value_or(NAN), p->z.value_or(NAN)},
            {p->pitch.value_or(NAN), p->roll.value_or(NAN), p->yaw.value_or(NAN)});
      return true;
    }
    if (m.channel == ct::kExposureChannel) {
      if (flavour_ == "agv") return false;
      auto ev = ct::parse_exposure(m.payload, &err);
      if (!ev) return reject(m, err);
      if (std::fabs(*ev) > kMaxExposureEv) return reject(m, "exposure " + std::to_string(*ev) + " EV is not physical (|EV| <= 20)");
      sim_->set_exposure(*ev);
      audit("exposure", {*ev, 0, 0}, {0, 0, 0});
      return flavour_ == "threejs";
    }
    return false;
  }

  // Finite numbers can still be absurd ({"dx": 1e300} used to abort the ray caster): a backend
  // refuses motions no spacecraft makes, with a warning, and keeps serving.
  static constexpr double kMaxTranslationM = 1000, kMaxPositionM = 1e5, kMaxRotationRad = 2 * M_PI, kMaxExposureEv = 20;
  static std::optional<std::string> non_physical(std::array<double, 3> d, double max_d, std::array<double, 3> r, double max_r) {
    for (double v : d)
      if (std::fabs(v) > max_d)
        return "a translation or position of " + std::to_string(v) + " m is not physical (limit " + std::to_string(max_d) + " m)";
    for (double v : r)
      if (std::fabs(v) > max_r) return "a rotation of " + std::to_string(v) + " rad is not physical (limit 2 pi)";
    return std::nullopt;
  }

  // --truth-log: every executed command and the pose it led to, one JSON line each, and every refused
  // one (kind "refused"): the audit trail tests use to prove that no executed motion broke a limit.
  // sent: the command's own timestamp (the contract's "timestamp": when its sender stamped it), as sent_ns
  void audit(const char* kind, std::array<double, 3> d, std::array<double, 3> r, const std::string& sent = "") {
    if (!truth_log_) return;
    const Pose& p = sim_->pose();
    const Euler e = euler_from_quat(p.orientation);
    nlohmann::json j{{"kind", kind},
                     {"wall_ns", wall_ns()},
                     {"command", {{"d", d}, {"rpy_rad", r}}},
                     {"position", {p.position.x(), p.position.y(), p.position.z()}},
                     {"attitude_rpy_rad", {e.pitch, e.roll, e.yaw}},
                     {"collisions", sim_->collisions()}};
    if (const auto stamp = ct::parse_stamp(sent)) j["sent_ns"] = *stamp;
    truth_log_->write(j);
  }

  static std::unique_ptr<TruthLog> open_truth_log(const Args& a) {
    if (!a.has("truth-log") || a.get("truth-log").empty()) return nullptr;
    std::error_code ec;
    const auto parent = std::filesystem::path(a.get("truth-log")).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    std::string err;
    if (!sm::files::append_whole(a.get("truth-log"), "", false, &err)) throw std::runtime_error("cannot open --truth-log: " + err);
    return std::make_unique<TruthLog>(a.get("truth-log"));
  }

  // A scene reset (contract.hpp): the same options as the command line build a new scene; what
  // the process was started with (Redis, key prefix, flavour, camera, rates) cannot change. Answers
  // on the reply key; returns whether the new scene is captured now (--capture-on-start).
  bool reset_scene(const sm::redis::Message& m) {
    std::string err;
    auto r = ct::parse_scene_reset(m.payload, &err);
    if (!r) return reject(m, err);
    ct::SceneResetReply reply;
    bool capture = false;
    try {
      std::vector<std::string> words = r->argv;
      if (!words.empty() && words.front().rfind("-", 0) != 0) words.erase(words.begin());  // the program
      std::vector<char*> argv{const_cast<char*>("sm-sim")};
      for (auto& w : words) argv.push_back(w.data());
      auto parsed = sm::cli::parse(static_cast<int>(argv.size()), argv.data(), 1, options());
      if (!parsed.error.empty()) throw std::runtime_error(parsed.error);
      Args a(parsed);
      // the connection the reset came over is the process's, whatever the options say; what the
      // process was started with besides cannot change
      static const char* const kConnection[] = {"redis-host", "redis-port", "redis-db", "redis-password-file", "redis-password-env"};
      static const char* const kStartOnly[] = {"flavour",    "camera",      "key-prefix",    "render-threads",
                                               "publish-hz", "max-seconds", "clock-offset-s"};
      for (const char* o : kStartOnly)
        if (a.get(o) != args_.get(o))
          throw std::runtime_error(std::string("--") + o + " cannot change in a scene reset (restart the backend)");
      for (const char* o : kConnection) a.keep(args_, o);
      Scene scene = build_scene(a);
      auto log_file = open_truth_log(a);  // both throw before anything changed
      truth_log_ = std::move(log_file);
      sim_ = std::make_unique<Simulator>(scene.model, std::move(scene.cfg));
      args_ = a;
      agv_.reset();
      scene_captures_ = 0;
      outage_logged_ = false;
      cmd_.command({"DEL", key(ct::kImageKey), key(ct::kSegmentationKey), key(ct::kLidarKey), key(ct::kPoseTruthKey)}, &err);
      last_ts_ = std::max(backend_ns(), last_ts_ + 1);
      reply.ok = true;
      reply.stamp_ns = last_ts_;
      capture = a.has("capture-on-start") || flavour_ != "airsim";
      log("I", "scene reset: " + sim_->config().satellite + ", " + a.get("task", "rendezvous-hold-front") + " " + a.get("condition", "C1") +
                   " (conditions " + sim_->config().condition_set + ", exposure " + std::to_string(sim_->config().initial_exposure) +
                   " EV)");
    } catch (const std::exception& e) {
      reply.ok = false;
      reply.error = e.what();
      log("W", std::string("scene reset refused: ") + e.what());
    }
    const std::string k = std::string(ct::kSceneResetReplyPrefix) + r->id;
    cmd_.command({"RPUSH", k, ct::scene_reset_reply_message(reply)}, &err);
    cmd_.command({"EXPIRE", k, "60"}, &err);
    return capture;
  }

  bool reject(const sm::redis::Message& m, const std::string& why) {
    log("W", "ignored message on " + m.channel + ": " + why + " (payload: " + m.payload.substr(0, 80) + ")");
    if (truth_log_) {  // refusals too: an audit shows what reached the backend, not only what it ran
      nlohmann::json j{
          {"kind", "refused"}, {"wall_ns", wall_ns()}, {"channel", m.channel}, {"why", why}, {"payload", m.payload.substr(0, 200)}};
      truth_log_->write(j);
    }
    return false;
  }

  // The backend's clock: ours plus --clock-offset-s.
  std::uint64_t backend_ns() const { return static_cast<std::uint64_t>(static_cast<std::int64_t>(wall_ns()) + clock_offset_ns_); }

  void queue_agv(const ct::PoseChange& c) {
    if (c.dz != 0 || c.dpitch != 0 || c.droll != 0) log("W", "agv: ignoring dz/dpitch/droll (3-DoF robot)");
    auto number = [&](const char* key, double fallback) { return args_.number(key, fallback); };
    AgvParams p;
    p.speeds = {number("agv-linear-mps", motion::kLinearMps), number("agv-angular-degps", motion::kAngularDegps),
                number("agv-settle-s", motion::kSettleS)};
    p.latency_s = number("command-latency-s", 0);
    p.accel_mps2 = number("agv-accel-mps2", 0);
    p.angular_accel_degps2 = number("agv-angular-accel-degps2", 0);
    p.drift = number("agv-drift-pct", 0) / 100.0;
    p.heading_drift_deg_per_m = number("agv-heading-drift-deg-per-m", 0);
    agv_.queue(c.dx, c.dy, c.dyaw, p);
    audit("pose_change", {c.dx, c.dy, c.dz}, {c.dpitch, c.droll, c.dyaw}, c.timestamp);
  }

  // topic.stop: brake now (after moving the robot up to this instant), drop every queued leg,
  // ignore motion until released. The stop's timestamp is the sender's clock (control, this host).
  bool on_stop(const sm::redis::Message& m) {
    std::string err;
    auto st = ct::parse_stop(m.payload, &err);
    if (!st) return reject(m, err);
    const std::uint64_t received = wall_ns();
    if (!st->engaged) {
      estopped_ = false;
      log("I", "agv: e-stop released (" + st->reason + ")");
      if (truth_log_) { truth_log_->write(nlohmann::json{{"kind", "estop_released"}, {"stamp_ns", received}}); }
      return false;
    }
    estopped_ = true;
    if (flavour_ != "agv") {
      log("W", "e-stop received (" + st->reason + "): this flavour moves at once, nothing is in motion");
      return false;
    }
    step_agv();  // up to now
    const double coast_s = agv_.brake();
    const auto sent = ct::parse_stamp(st->timestamp);
    const double after_ms = sent && *sent <= received ? (received - *sent) / 1e6 : NAN;
    char b[200];
    std::snprintf(b, sizeof b, "agv: e-stop (%s): received %.1f ms after it was engaged, halted %.1f ms after that", st->reason.c_str(),
                  after_ms, coast_s * 1000);
    log("W", b);
    if (truth_log_) {
      nlohmann::json j = {{"kind", "estop"},
                          {"stamp_ns", received},
                          {"received_after_ms", std::isfinite(after_ms) ? nlohmann::json(after_ms) : nlohmann::json()},
                          {"halt_after_ms", coast_s * 1000},
                          {"reason", st->reason}};
      truth_log_->write(j);
    }
    return false;
  }

  // Open-loop timed motion, integrated up to now (agv_drive.hpp).
  void step_agv() { agv_.advance(Clock::now(), *sim_); }

  void publish_capture() {
    const long outage = static_cast<long>(args_.number("outage-after", 0));
    if (outage > 0 && static_cast<long>(scene_captures_) >= outage) {
      if (!outage_logged_) log("W", "sensor outage injected: no captures after " + std::to_string(outage)), outage_logged_ = true;
      return;
    }
    std::uint64_t ts = std::max(backend_ns(), last_ts_ + 1);
    last_ts_ = ts;
    Capture c = sim_->capture(ts);
    const std::string stamp = std::to_string(ts);
    const std::string prefix = flavour_ == "threejs" ? "capture_" : flavour_ == "agv" ? "agv_color_" : "";
    const std::string name = prefix + stamp + ".png";
    // the segmentation PNG on a second thread while this one encodes the RGB frame
    std::future<std::vector<std::uint8_t>> seg_job;
    auto encode_seg = [&c] { return codec::encode_png(c.segmentation.pixels.data(), c.segmentation.width, c.segmentation.height, 3); };
    if (flavour_ != "agv") seg_job = std::async(sim_->config().render_threads > 1 ? std::launch::async : std::launch::deferred, encode_seg);
    auto rgb_png = codec::encode_png(c.rgb.pixels.data(), c.rgb.width, c.rgb.height, 3);
    const std::string image = ct::image_message(name, ts, c.rgb.width, c.rgb.height, rgb_png);
    ct::LidarMessage lidar;
    lidar.stamp_ns = ts;
    lidar.xyz = c.lidar.xyz;
    lidar.total_points = c.lidar_dropped ? 0 : static_cast<std::uint32_t>(c.lidar.total_points);
    if (flavour_ == "agv") {  // LaserScan fields of the lab robot's bridge
      lidar.has_scan_fields = true;
      lidar.angle_min = c.lidar.angle_min, lidar.angle_max = c.lidar.angle_max, lidar.angle_increment = c.lidar.angle_increment;
      lidar.range_min = c.lidar.range_min, lidar.range_max = c.lidar.range_max;
    }
    lidar = ct::lidar_in_frame(std::move(lidar), ct::LidarFrame::Body, lidar_frame_);
    std::string err;
    auto truth = c.pose_truth;
    if (args_.get("truth-fields", "full") == "contract") {  // as the reference's bridges write it: no SpaceMind extras
      truth.surface_distance_m.reset(), truth.body_surface_distance_m.reset(), truth.collision.reset(), truth.collision_count.reset();
      truth.delta_v_used_mps.reset(), truth.sim_time_s.reset(), truth.exposure_value.reset();
    }
    bool ok = cmd_.command({"SET", key(ct::kPoseTruthKey), ct::pose_truth_message(truth)}, &err).has_value();
    ok = ok && cmd_.command({"SET", key(ct::kLidarKey), ct::lidar_message(lidar)}, &err).has_value();
    if (ok && flavour_ != "agv") {
      auto seg_png = seg_job.get();
      ok = cmd_.command(
                   {"SET", key(ct::kSegmentationKey), ct::image_message(name, ts, c.segmentation.width, c.segmentation.height, seg_png)},
                   &err)
               .has_value();
    }
    // The key first, then the notification: whoever reacts to topic.img finds the same frame there.
    ok = ok && cmd_.command({"SET", key(ct::kImageKey), image}, &err).has_value();
    ok = ok && cmd_.command({"PUBLISH", ct::kImageChannel, image}, &err).has_value();
    if (!ok) {
      log("W", "capture not published: " + err);
      sub_.close();
      return;
    }
    ++captures_;
    ++scene_captures_;
  }

  Args args_;
  std::unique_ptr<Simulator> sim_;
  std::unique_ptr<TruthLog> truth_log_;
  std::string prefix_, flavour_;
  ct::LidarFrame lidar_frame_ = ct::LidarFrame::Body;  // what latest_lidar_data is written in (--lidar-frame)
  sm::redis::Options redis_;
  sm::redis::Client cmd_, sub_;
  double publish_hz_ = 2, max_seconds_ = 0;
  std::int64_t clock_offset_ns_ = 0;
  bool warned_ = false, connected_once_ = false, outage_logged_ = false;
  std::uint64_t last_ts_ = 0, captures_ = 0, scene_captures_ = 0;  // captures: since start, and of this scene
  AgvDrive agv_;
  bool estopped_ = false;  // topic.stop engaged: motion ignored until released
};

}  // namespace

int main(int argc, char** argv) {
  auto parsed = sm::cli::parse(argc, argv, 1, options());
  if (!parsed.error.empty()) {
    std::fprintf(stderr, "sm-sim: %s\n%s", parsed.error.c_str(), sm::cli::usage("sm-sim", options()).c_str());
    return 64;
  }
  if (parsed.help) return std::fputs(sm::cli::usage("sm-sim", options()).c_str(), stdout), 0;
  Args a(parsed);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);
  sm::codec::keep_large_buffers_in_heap();
  try {
    Scene scene = build_scene(a);
    SimProcess p(a, std::move(scene));
    return p.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "E sm-sim: %s\n", e.what());
    return 2;
  }
}
