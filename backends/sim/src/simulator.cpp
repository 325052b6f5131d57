#include "spacemind/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "spacemind/paths.hpp"

namespace sm::sim {

std::string default_scenarios_file() { return paths::config_file("sim/scenarios.json"); }

namespace {
std::string keys_of(const nlohmann::json& obj) {
  std::string s;
  for (auto it = obj.begin(); it != obj.end(); ++it) s += (s.empty() ? "" : ", ") + it.key();
  return s;
}
}  // namespace

void apply_preset(SimConfig& cfg, const std::string& task, const std::string& condition, const std::vector<std::string>& stress,
                  const std::string& scenarios_file, const std::string& condition_set) {
  const std::string file = scenarios_file.empty() ? default_scenarios_file() : scenarios_file;
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open scenario file " + file);
  auto doc = nlohmann::json::parse(in, nullptr, false);
  if (doc.is_discarded()) throw std::runtime_error(file + ": not valid JSON");
  const auto& conds = doc.at("conditions");
  if (!conds.contains(condition)) throw std::runtime_error("unknown condition '" + condition + "' (known: " + keys_of(conds) + ")");
  const auto& per_task = conds.at(condition);
  if (!per_task.contains(task)) throw std::runtime_error("no initial condition for task '" + task + "' (known: " + keys_of(per_task) + ")");
  const auto& ic = per_task.at(task);
  cfg.initial.position = Vec3(ic.at("position")[0].get<double>(), ic.at("position")[1].get<double>(), ic.at("position")[2].get<double>());
  cfg.initial.orientation = quat_from_euler(Euler{0, 0, ic.value("yaw", 0.0)});
  cfg.initial_exposure = ic.value("exposure", 0.0);
  const auto sets = doc.value("condition_sets", nlohmann::json::object());
  if (!sets.contains(condition_set))
    throw std::runtime_error("unknown condition set '" + condition_set + "' (known: " + keys_of(sets) + ")");
  const auto& set = sets.at(condition_set);
  const auto tasks = set.value("tasks", nlohmann::json::array());
  if (set.contains("exposure") && std::find(tasks.begin(), tasks.end(), task) != tasks.end()) {
    if (!set["exposure"].contains(condition))
      throw std::runtime_error("condition set '" + condition_set + "' has no exposure for " + condition);
    cfg.initial_exposure = set["exposure"][condition].get<double>();
  }
  const auto& st = doc.at("stress");
  for (const auto& name : stress) {
    if (!st.contains(name)) throw std::runtime_error("unknown stress preset '" + name + "' (known: " + keys_of(st) + ")");
    const auto& s = st.at(name);
    cfg.spin_deg_s = s.value("spin_deg_s", cfg.spin_deg_s);
    cfg.spin_axis = s.value("spin_axis", cfg.spin_axis);
    cfg.noise_pos_m = s.value("noise_pos_m", cfg.noise_pos_m);
    cfg.noise_att_rad = s.value("noise_att_rad", cfg.noise_att_rad);
    cfg.fault_axis = s.value("fault_axis", cfg.fault_axis);
    cfg.fault_scale = s.value("fault_scale", cfg.fault_scale);
    cfg.lidar_dropout = s.value("lidar_dropout", cfg.lidar_dropout);
    cfg.exposure_disturb_step = s.value("exposure_disturb_step", cfg.exposure_disturb_step);
    cfg.exposure_disturb_value = s.value("exposure_disturb_value", cfg.exposure_disturb_value);
  }
}

Simulator::Simulator(const SatelliteModel& model, SimConfig cfg)
    : cfg_(std::move(cfg)),
      renderer_(model, cfg_.camera, cfg_.lidar),
      pose_(cfg_.initial),
      exposure_(cfg_.initial_exposure),
      rng_(cfg_.seed) {
  renderer_.set_threads(cfg_.render_threads);
}

Quat Simulator::spin_attitude() const {
  if (cfg_.spin_deg_s == 0) return Quat::Identity();
  Vec3 axis = cfg_.spin_axis == "pitch" ? Vec3::UnitY() : cfg_.spin_axis == "tumble" ? Vec3(1, 1, 1).normalized() : Vec3::UnitZ();
  return Quat(Eigen::AngleAxisd(rad(cfg_.spin_deg_s) * sim_time_, axis));
}

namespace {
// Clohessy-Wiltshire in Hill axes (x radial out, y along-track, z cross-track); world: x along-track,
// y cross-track, z down (towards Earth), so hill = (-z, x, y).
Vec3 to_hill(const Vec3& w) { return Vec3(-w.z(), w.x(), w.y()); }
Vec3 from_hill(const Vec3& h) { return Vec3(h.y(), h.z(), -h.x()); }
void cw_accel(double n, const Vec3& p, const Vec3& v, Vec3* a) {
  *a = Vec3(3 * n * n * p.x() + 2 * n * v.y(), -2 * n * v.x(), -n * n * p.z());
}
void cw_propagate(double n, Vec3& p, Vec3& v, double T) {  // RK4 in Hill axes
  const int steps = std::max(1, static_cast<int>(std::ceil(T / 0.5)));
  const double h = T / steps;
  for (int i = 0; i < steps; ++i) {
    Vec3 a1, a2, a3, a4;
    cw_accel(n, p, v, &a1);
    Vec3 p2 = p + v * (h / 2), v2 = v + a1 * (h / 2);
    cw_accel(n, p2, v2, &a2);
    Vec3 p3 = p + v2 * (h / 2), v3 = v + a2 * (h / 2);
    cw_accel(n, p3, v3, &a3);
    Vec3 p4 = p + v3 * h, v4 = v + a3 * h;
    cw_accel(n, p4, v4, &a4);
    p += (v + 2 * v2 + 2 * v3 + v4) * (h / 6);
    v += (a1 + 2 * a2 + 2 * a3 + a4) * (h / 6);
  }
}
}  // namespace

void Simulator::drift(double dt_s) {
  if (dt_s <= 0) return;
  sim_time_ += dt_s;
  if (cfg_.dynamics != "cw") return;
  Vec3 p = to_hill(pose_.position), v = to_hill(velocity_);
  Pose before = pose_;
  cw_propagate(cfg_.mean_motion_rad_s, p, v, dt_s);
  Pose after = pose_;
  after.position = from_hill(p);
  velocity_ = from_hill(v);
  if (renderer_.collides(before, after, cfg_.servicer_half_extents)) ++collisions_, collided_since_capture_ = true;
  pose_ = after;
}

void Simulator::advance(double dt_s) {
  drift(dt_s);
  renderer_.set_target_attitude(spin_attitude());
}

void Simulator::move_to(const Pose& next) {
  renderer_.set_target_attitude(spin_attitude());
  if (renderer_.collides(pose_, next, cfg_.servicer_half_extents)) {
    ++collisions_;
    collided_since_capture_ = true;
  }
  pose_ = next;
}

void Simulator::pose_change(Vec3 d, Euler r) {
  ++commands_;
  drift(cfg_.command_dt_s);
  if (cfg_.flavour == "agv") {  // 3-DoF: the lab robot executes dx, dy, dyaw only
    if (d.z() != 0 || r.pitch != 0 || r.roll != 0) warnings_.push_back("agv: ignoring dz/dpitch/droll");
    d.z() = 0, r.pitch = 0, r.roll = 0;
  }
  if (cfg_.noise_pos_m > 0 || cfg_.noise_att_rad > 0) {  // E3N: on all six components, zero commands too
    std::normal_distribution<double> np(0, cfg_.noise_pos_m > 0 ? cfg_.noise_pos_m : 1),
        na(0, cfg_.noise_att_rad > 0 ? cfg_.noise_att_rad : 1);
    if (cfg_.noise_pos_m > 0) d += Vec3(np(rng_), np(rng_), np(rng_));
    if (cfg_.noise_att_rad > 0) r.pitch += na(rng_), r.roll += na(rng_), r.yaw += na(rng_);
  }
  if (cfg_.fault_axis == "dx") d.x() *= cfg_.fault_scale;  // E3F, after noise
  if (cfg_.fault_axis == "dy") d.y() *= cfg_.fault_scale;
  if (cfg_.fault_axis == "dz") d.z() *= cfg_.fault_scale;
  if (cfg_.exposure_disturb_step > 0 && commands_ == cfg_.exposure_disturb_step) exposure_ = cfg_.exposure_disturb_value;

  Pose next = apply_pose_change(pose_, d, r);
  if (cfg_.dynamics == "cw" && d.norm() > 0) {
    // Two impulses: leave on the transfer that reaches the commanded point after transfer_s, then brake.
    const double n = cfg_.mean_motion_rad_s, T = cfg_.transfer_s;
    Eigen::Matrix3d Phi_rr, Phi_rv;
    for (int k = 0; k < 3; ++k) {
      Vec3 p = Vec3::Unit(k), v = Vec3::Zero();
      cw_propagate(n, p, v, T);
      Phi_rr.col(k) = p;
      p = Vec3::Zero(), v = Vec3::Unit(k);
      cw_propagate(n, p, v, T);
      Phi_rv.col(k) = p;
    }
    Vec3 p0 = to_hill(pose_.position), target = to_hill(next.position);
    Vec3 v_needed = Phi_rv.fullPivLu().solve(target - Phi_rr * p0);
    Vec3 v_now = to_hill(velocity_);
    Vec3 p = p0, v = v_needed;
    cw_propagate(n, p, v, T);
    delta_v_ += (v_needed - v_now).norm() + v.norm();
    sim_time_ += T;
    next.position = from_hill(p);
    velocity_ = Vec3::Zero();
  }
  move_to(next);
}

void Simulator::set_pose(std::optional<double> x, std::optional<double> y, std::optional<double> z, std::optional<double> pitch,
                         std::optional<double> roll, std::optional<double> yaw) {
  ++commands_;
  Pose next = pose_;
  if (x) next.position.x() = *x;
  if (y) next.position.y() = *y;
  if (z) next.position.z() = *z;
  Euler e = euler_from_quat(pose_.orientation);
  if (pitch) e.pitch = *pitch;
  if (roll) e.roll = *roll;
  if (yaw) e.yaw = *yaw;
  next.orientation = quat_from_euler(e);
  velocity_ = Vec3::Zero();
  move_to(next);
}

void Simulator::set_exposure(double ev) { exposure_ = cfg_.flavour == "threejs" ? std::clamp(ev, -3.0, 3.0) : ev; }

contract::PoseTruth Simulator::truth(std::uint64_t stamp_ns) const {
  const Vec3 cam = camera_position(pose_);
  const Vec3 rel = pose_.orientation.conjugate() * (Vec3::Zero() - cam);
  const Euler e = euler_from_quat(pose_.orientation);
  const Quat& q = pose_.orientation;
  const Quat& tq = renderer_.target_attitude();
  auto v3 = [](const Vec3& v) { return contract::Vec3{v.x(), v.y(), v.z()}; };
  auto q4 = [](const Quat& x) { return contract::Quat{x.w(), x.x(), x.y(), x.z()}; };
  contract::PoseTruth t;
  t.stamp_ns = stamp_ns;
  t.relative_position = v3(rel);
  t.distance = rel.norm();
  t.azimuth_deg = rel.x() == 0 && rel.y() == 0 ? 0.0 : deg(std::atan2(rel.y(), rel.x()));
  t.elevation_deg = deg(std::atan2(-rel.z(), std::hypot(rel.x(), rel.y())));
  t.servicer_position = v3(pose_.position);
  t.servicer_orientation = q4(q);
  t.servicer_attitude = contract::Rpy{e.pitch, e.roll, e.yaw};
  t.velocity_world_mps = v3(velocity_);
  t.angular_velocity_rad_s = contract::Rpy{};
  t.camera_position = v3(cam);
  t.camera_forward = v3(q * Vec3::UnitX());
  t.camera_up = v3(q * Vec3(0, 0, -1));
  // SpaceMind extras (referee only): geometry the reference could not give.
  t.target_name = renderer_.model().name;
  t.target_attitude = q4(tq);
  t.surface_distance_m = renderer_.surface_distance(cam);
  t.body_surface_distance_m = renderer_.surface_distance(pose_.position);
  t.collision = collided_since_capture_;
  t.collision_count = collisions_;
  t.delta_v_used_mps = delta_v_;
  t.sim_time_s = sim_time_;
  t.exposure_value = exposure_;
  return t;
}

Capture Simulator::capture(std::uint64_t stamp_ns) {
  Capture c;
  c.stamp_ns = stamp_ns;
  renderer_.set_target_attitude(spin_attitude());
  renderer_.render(pose_, exposure_, &c.rgb, cfg_.flavour == "agv" ? nullptr : &c.segmentation);
  std::mt19937_64 noise(cfg_.seed * 1000003u + frames_);
  c.lidar = cfg_.flavour == "agv" ? renderer_.scan2d(pose_, 720, noise) : renderer_.lidar(pose_, noise, 42);
  if (cfg_.lidar_dropout > 0) {
    std::uniform_real_distribution<double> u(0, 1);
    if (u(rng_) < cfg_.lidar_dropout) {  // E4L: the whole cloud is lost
      c.lidar_dropped = true;
      c.lidar = LidarScan{};
    }
  }
  c.pose_truth = truth(stamp_ns);
  collided_since_capture_ = false;
  ++frames_;
  return c;
}

}  // namespace sm::sim
