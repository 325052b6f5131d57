// The simulated world behind the Redis contract: servicer pose (kinematic or Clohessy-Wiltshire
// relative dynamics), target spin, exposure, stress injections, geometric collisions, and captures
// (RGB + segmentation + LiDAR + hidden truth). No I/O: the sm-sim program wires it to Redis.
#pragma once

#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/redis/contract.hpp"
#include "spacemind/sim/renderer.hpp"

namespace sm::sim {

struct SimConfig {
  std::string satellite = "CAPSTONE";
  std::string flavour = "airsim";  // airsim | threejs | agv (capture semantics of the real backends)
  CameraModel camera = CameraModel::airsim();
  LidarModel lidar;
  Pose initial{Vec3(-11, 0, 0), Quat::Identity()};
  double initial_exposure = 0;
  std::string condition_set = "reference-code";  // which variant of C1-C3 (libs/protocol)
  std::string dynamics = "kinematic";            // kinematic | cw
  double mean_motion_rad_s = 0.00113;            // CW: ~92 min low Earth orbit
  double transfer_s = 20;                        // CW: time of flight for one commanded translation
  double command_dt_s = 1.0;                     // time that passes per command (spin, drift)
  // stress injections
  double spin_deg_s = 0;
  std::string spin_axis = "yaw";  // yaw | pitch | tumble ((1,1,1)/sqrt 3)
  double noise_pos_m = 0, noise_att_rad = 0;
  std::string fault_axis;  // "", dx, dy, dz
  double fault_scale = 1.0;
  double lidar_dropout = 0;
  int exposure_disturb_step = 0;  // 0 = off
  double exposure_disturb_value = -3;
  std::uint64_t seed = 42;
  int render_threads = 1;                        // threads sharing each render (the image does not depend on it)
  Vec3 servicer_half_extents{0.45, 0.35, 0.35};  // servicer box 0.9 x 0.7 x 0.7 m
};

// Applies a condition (C1-C3) for a task and any stress presets (E1, E3N, ...), from scenarios.json,
// in one of its condition sets (reference-code: the table as it is; paper: the paper's exposures;
// libs/protocol). Throws std::runtime_error with the known names when one is unknown.
void apply_preset(SimConfig& cfg, const std::string& task, const std::string& condition, const std::vector<std::string>& stress,
                  const std::string& scenarios_file = "", const std::string& condition_set = "reference-code");
std::string default_scenarios_file();

struct Capture {
  std::uint64_t stamp_ns = 0;
  Image8 rgb, segmentation;
  LidarScan lidar;
  bool lidar_dropped = false;
  contract::PoseTruth pose_truth;  // latest_pose_truth (referee only)
};

class Simulator {
 public:
  Simulator(const SatelliteModel& model, SimConfig cfg);

  // A body-frame pose change (m, rad) after noise and fault injection; AGV flavour keeps dx, dy, dyaw.
  void pose_change(Vec3 d, Euler r);
  // Absolute pose; missing fields keep their value.
  void set_pose(std::optional<double> x, std::optional<double> y, std::optional<double> z, std::optional<double> pitch,
                std::optional<double> roll, std::optional<double> yaw);
  void set_exposure(double ev);
  // Time passes without a command (periodic ticks): spin and, in CW mode, drift.
  void advance(double dt_s);
  Capture capture(std::uint64_t stamp_ns);

  const Pose& pose() const { return pose_; }
  double exposure() const { return exposure_; }
  double delta_v_used() const { return delta_v_; }
  int collisions() const { return collisions_; }
  int commands() const { return commands_; }
  double sim_time() const { return sim_time_; }
  const SimConfig& config() const { return cfg_; }
  Renderer& renderer() { return renderer_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  void move_to(const Pose& next);
  void drift(double dt_s);
  Quat spin_attitude() const;
  contract::PoseTruth truth(std::uint64_t stamp_ns) const;

  SimConfig cfg_;
  Renderer renderer_;
  Pose pose_;
  Vec3 velocity_ = Vec3::Zero();  // world, m/s (CW mode)
  double exposure_ = 0;
  double sim_time_ = 0;
  double delta_v_ = 0;
  int collisions_ = 0;
  bool collided_since_capture_ = false;
  int commands_ = 0;
  std::uint64_t frames_ = 0;
  std::mt19937_64 rng_;
  std::vector<std::string> warnings_;
};

}  // namespace sm::sim
