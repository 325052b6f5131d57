// sm-sim's options, the scene they describe, and the truth log (scene.hpp).
#include "scene.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "spacemind/motion/legs.hpp"
#include "spacemind/protocol/protocol.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/sim/mesh_loader.hpp"

namespace sm::sim_main {

using namespace sm::sim;

void log(const char* level, const std::string& text) { std::fprintf(stderr, "%s sm-sim: %s\n", level, text.c_str()); }

std::uint64_t wall_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

void TruthLog::write(const nlohmann::json& line) {
  std::string err;
  if (!sm::record::append_line(path_, line, false, &err)) {
    if (!warned_) log("E", "truth log: " + err + " (audit lines are lost while this lasts)");
    warned_ = true;
  } else {
    warned_ = false;
  }
}

Scene build_scene(const Args& a) {
  Scene scene;
  SimConfig& cfg = scene.cfg;
  cfg.satellite = a.get("satellite", "CAPSTONE");
  cfg.flavour = a.get("flavour", "airsim");
  if (cfg.flavour != "airsim" && cfg.flavour != "threejs" && cfg.flavour != "agv")
    throw std::runtime_error("unknown flavour '" + cfg.flavour + "' (airsim, threejs, agv)");
  std::string cam = a.get("camera", cfg.flavour == "airsim" ? "airsim" : "vga");
  if (cam == "airsim")
    cfg.camera = CameraModel::airsim();
  else if (cam == "vga")
    cfg.camera = CameraModel::vga();
  else {
    int w = 0, h = 0;
    if (std::sscanf(cam.c_str(), "%dx%d", &w, &h) != 2 || w <= 0 || h <= 0 || w > 8192 || h > 8192)
      throw std::runtime_error("--camera must be airsim, vga or WIDTHxHEIGHT");
    cfg.camera = CameraModel{w, h, 50.0};
  }
  if (a.has("fov")) cfg.camera.hfov_deg = a.number("fov", cfg.camera.hfov_deg);
  cfg.dynamics = a.get("dynamics", "kinematic");
  cfg.seed = static_cast<std::uint64_t>(a.number("seed", 42));
  cfg.lidar.noise_sigma_m = a.number("lidar-noise", 0.01);
  const int cores = static_cast<int>(std::max(1u, std::min(4u, std::thread::hardware_concurrency())));
  cfg.render_threads = static_cast<int>(a.number("render-threads", cores));
  std::vector<std::string> stress;
  std::istringstream in(a.get("stress"));
  for (std::string s; std::getline(in, s, ',');)
    if (!s.empty() && s != "none") stress.push_back(s);  // "none": no stress (deployments pass it as a default)
  const auto protocol = sm::protocol::parse(a.get("protocol", "spacemind"));
  if (!protocol) throw std::runtime_error("--protocol must be paper or spacemind, got '" + a.get("protocol") + "'");
  cfg.condition_set = sm::protocol::condition_set(*protocol, a.get("condition-set", ""));
  apply_preset(cfg, a.get("task", "rendezvous-hold-front"), a.get("condition", "C1"), stress, "", cfg.condition_set);
  if (a.has("start-pose")) {  // the servicer placed by hand instead of the task's preset (tests, lab rehearsals)
    double x = 0, y = 0, z = 0, yaw_deg = 0;
    char tail = 0;
    const std::string v = a.get("start-pose");
    if (std::sscanf(v.c_str(), "%lf,%lf,%lf,%lf%c", &x, &y, &z, &yaw_deg, &tail) != 4 || !std::isfinite(x) || !std::isfinite(y) ||
        !std::isfinite(z) || !std::isfinite(yaw_deg) || std::abs(x) > 1e5 || std::abs(y) > 1e5 || std::abs(z) > 1e5)
      throw std::runtime_error("--start-pose must be X,Y,Z,YAW_DEG (world frame, m and degrees), got '" + v + "'");
    cfg.initial.position = Vec3(x, y, z);
    cfg.initial.orientation = quat_from_euler(Euler{0, 0, yaw_deg * M_PI / 180.0});
  }
  auto models = load_satellites(a.get("satellites", default_satellites_file()));
  const SatelliteModel* m = find_model(models, cfg.satellite);
  if (!m) {
    std::string known;
    for (const auto& x : models) known += (known.empty() ? "" : ", ") + x.name;
    throw std::runtime_error("unknown satellite '" + cfg.satellite + "' (known: " + known + ")");
  }
  std::string mesh_note;  // --mesh-dir: DIR/<satellite>.fbx when there is one, else the procedural model
  const SatelliteModel target = select_model(*m, a.get("mesh-dir"), &mesh_note);
  if (!mesh_note.empty()) log(target.source.empty() ? "W" : "I", mesh_note);
  m = &target;
  const std::string anomaly = a.get("anomaly", "none");
  scene.model = m->with_variant(anomaly);
  if (a.has("mockup-diameter-m")) {                         // a lab mock-up: the same shape at another size (the paper's are 1 m)
    const double dia = a.number("mockup-diameter-m", 1.0);  // 0.05 to 100 m, checked when parsed
    const float k = static_cast<float>(dia / scene.model.max_diameter_m);
    for (auto& part : scene.model.parts)
      for (auto& v : part.mesh.vertices) v *= k;
    scene.model.max_diameter_m = dia;
  }
  if (anomaly != "none" && m->variants.at(anomaly).spin_deg_s != 0) {  // a tumbling target
    cfg.spin_deg_s = m->variants.at(anomaly).spin_deg_s;
    cfg.spin_axis = m->variants.at(anomaly).spin_axis.empty() ? "tumble" : m->variants.at(anomaly).spin_axis;
  }
  return scene;
}

const std::vector<sm::cli::Option>& options() {
  using O = sm::cli::Option;
  static const std::vector<sm::cli::Option> o = {
      O::Int("redis-port", "PORT", "Redis port", 1, 65535, 6379),
      {"redis-host", "HOST", "Redis host (default 127.0.0.1)"},
      O::Int("redis-db", "N", "Redis database", 0, 15, 0),
      {"redis-password-file", "FILE", "a file holding the Redis AUTH password (mode 600; never the password itself on a command line)"},
      {"redis-password-env", "VAR", "or: the environment variable holding it"},
      {"key-prefix", "TEXT", "prefix of the latest_* keys (the lab bridge uses agv_test:)"},
      {"satellite", "NAME", "target model (config/sim/satellites.json)"},
      {"satellites", "FILE", "another models file"},
      {"mesh-dir", "DIR",
       "fly DIR/<satellite>.fbx (the NASA meshes, config/sim/mesh_parts.json) where it exists; empty: the procedural models"},
      {"anomaly", "NAME", "an anomaly variant of the target (wing_missing, antenna_broken, tumbling, ...), or none"},
      {"flavour", "airsim|threejs|agv", "capture semantics of the backend stood in for"},
      {"task", "TASK", "task preset (initial pose)"},
      {"condition", "C1|C2|C3", "initial condition"},
      {"protocol", "paper|spacemind", "whose semantics (libs/protocol): paper takes the paper's initial conditions"},
      {"condition-set", "paper|reference-code", "the initial conditions' variant (default: the protocol's)"},
      {"start-pose", "X,Y,Z,YAW_DEG",
       "place the servicer here (world frame: x forward, y right, z down; the target at the origin) instead of the task's initial "
       "condition"},
      {"stress", "E1,E3N,...", "stress presets, or none"},
      O::Int("seed", "N", "random seed (noise, dropouts)", 0, 4294967295.0, 42),
      {"camera", "airsim|vga|WxH", "camera size"},
      O::Number("fov", "DEG", "horizontal field of view", 1, 179, std::nullopt, "deg"),
      {"lidar-frame", "body|rep103",
       "the frame of latest_lidar_data: body (y right, z down) or rep103 (ROS: y left, z up; the lab bridge's LaserScan); default rep103 "
       "for agv, else body"},
      {"truth-fields", "full|contract",
       "latest_pose_truth: full (SpaceMind's extras: surface distance, contacts) or contract (the reference bridges' fields only)"},
      O::Number("mockup-diameter-m", "M", "scale the target to this diameter (a lab mock-up; the paper's are 1 m)", 0.05, 100, std::nullopt,
                "m"),
      {"dynamics", "kinematic|cw", "kinematic, or Clohessy-Wiltshire relative dynamics"},
      O::Number("lidar-noise", "M", "LiDAR range noise sigma", 0, 10, 0.01, "m"),
      {"capture-on-start", "", "publish a capture as soon as Redis is reachable"},
      O::Number("max-seconds", "S", "stop after S seconds (0: run until SIGINT/SIGTERM)", 0, 1e8, 0, "s"),
      O::Int("outage-after", "N", "fault injection: the sensors go silent after N captures (0: never)", 0, 1e9, 0),
      O::Int("render-threads", "N", "threads per capture (the frames do not depend on it; default: the cores, at most 4)", 1, 64),
      O::Number("publish-hz", "HZ", "periodic captures for threejs/agv (default 2, agv 10)", 0.01, 1000, std::nullopt, "Hz"),
      O::Number("clock-offset-s", "S", "the backend's clock runs S s off this host's (every stamp it writes)", -1e6, 1e6, 0, "s"),
      O::Number("agv-linear-mps", "V", "agv: forward and lateral speed", 0.001, 10, sm::motion::kLinearMps, "m/s"),
      O::Number("agv-angular-degps", "W", "agv: yaw rate", 0.001, 720, sm::motion::kAngularDegps, "deg/s"),
      O::Number("agv-settle-s", "S", "agv: stop and settle after each leg", 0, 60, sm::motion::kSettleS, "s"),
      O::Number("command-latency-s", "S", "agv: from a command to the wheels moving", 0, 60, 0, "s"),
      O::Number("agv-accel-mps2", "A", "agv: linear acceleration limit (0: speed changes at once)", 0, 100, 0, "m/s^2"),
      O::Number("agv-angular-accel-degps2", "A", "agv: yaw acceleration limit (0: at once)", 0, 10000, 0, "deg/s^2"),
      O::Number("agv-drift-pct", "P", "agv: odometry error of each leg (1 sigma; seeded by --seed)", 0, 100, 0, "%"),
      O::Number("agv-heading-drift-deg-per-m", "D", "agv: yaw creep while driving", -90, 90, 0, "deg/m"),
      {"truth-log", "FILE", "append every executed command and the pose it led to (JSONL), for audits"},
  };
  return o;
}

}  // namespace sm::sim_main
