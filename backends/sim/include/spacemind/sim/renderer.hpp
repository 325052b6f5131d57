// Ray-cast sensors with Embree: RGB with sun lighting, shadows and exposure; part segmentation;
// LiDAR points in the camera frame with occlusion, range limit and noise; plus the geometry queries
// the simulator needs (swept collision, distance to the surface). The target sits at the world
// origin with an attitude (spin); rays are taken into the target frame, the mesh never moves.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "spacemind/sim/frames.hpp"
#include "spacemind/sim/model.hpp"

namespace sm::sim {

struct CameraModel {
  int width = 1024;
  int height = 1024;
  double hfov_deg = 50.0;  // horizontal field of view
  static CameraModel airsim() { return {1024, 1024, 50.0}; }
  static CameraModel vga() { return {640, 480, 75.18}; }  // the Three.js environment: 60 deg vertical
  double focal_px() const;
};

struct LidarModel {
  double hfov_deg = 40.0, vfov_deg = 40.0;  // AirSim setup: +-20 deg
  int columns = 96, rows = 96;              // rays cast per scan
  double range_min_m = 0.05, range_max_m = 100.0;
  double noise_sigma_m = 0.0;  // Gaussian range noise
  int max_points = 300;        // down-sampled like the reference
};

struct Lighting {
  Vec3 to_sun = Vec3(-30, -20, -15).normalized();  // world direction towards the sun
  double sun = 1.0;
  double ambient = 0.12;
  double exposure_gain = 0.7;  // radiance -> linear sensor value at 0 EV
};

struct Image8 {
  int width = 0, height = 0, channels = 3;
  std::vector<std::uint8_t> pixels;  // row-major, rgb
};

struct LidarScan {
  std::vector<float> xyz;        // camera frame, m, flat
  std::size_t total_points = 0;  // returns before down-sampling
  // 2-D scans (the lab robot's LaserScan) only; all zero for 3-D scans.
  double angle_min = 0, angle_max = 0, angle_increment = 0, range_min = 0, range_max = 0;
};

class Renderer {
 public:
  Renderer(const SatelliteModel& model, CameraModel camera, LidarModel lidar, Lighting light = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  void set_target_attitude(const Quat& q) { target_q_ = q.normalized(); }
  // Threads that share one render (interleaved 4-row bands; same image for any count). Default 1.
  void set_threads(int n) { threads_ = std::max(1, std::min(n, 64)); }
  const Quat& target_attitude() const { return target_q_; }
  const CameraModel& camera() const { return camera_; }
  const SatelliteModel& model() const { return model_; }

  // RGB (exposure in EV stops, saturating) and segmentation (fixed colour per part class, black
  // background), one ray per pixel, rendered together.
  void render(const Pose& servicer, double exposure_ev, Image8* rgb, Image8* segmentation) const;
  LidarScan lidar(const Pose& servicer, std::mt19937_64& noise, std::uint64_t sample_seed) const;
  // A planar 360 deg scan in the body's x-y plane from the sensor position (the lab robot's LaserScan):
  // every in-range return as (r cos a, r sin a, 0), a measured towards +y (right), no cap.
  LidarScan scan2d(const Pose& servicer, int beams, std::mt19937_64& noise) const;

  // True when the servicer body (a box of the given half extents, body frame) touches the target
  // anywhere on the straight motion from `from` to `to`, or ends inside it.
  bool collides(const Pose& from, const Pose& to, const Vec3& body_half_extents) const;
  // Distance from a world point to the target's surface, m.
  double surface_distance(const Vec3& world_point) const;
  // Projected pixel of a world point (camera frame x must be > 0).
  bool project(const Pose& servicer, const Vec3& world_point, double* u, double* v) const;

 private:
  struct Hit {
    bool hit = false;
    float t = 0;
    int part = -1;
    Vec3 normal_target;  // unit, facing the ray
  };
  Hit cast(const Vec3& origin_target, const Vec3& dir_target, float tnear, float tfar) const;
  bool occluded(const Vec3& origin_target, const Vec3& dir_target, float tfar) const;
  bool inside(const Vec3& point_target) const;

  SatelliteModel model_;
  CameraModel camera_;
  int threads_ = 1;
  LidarModel lidar_;
  Lighting light_;
  Quat target_q_ = Quat::Identity();
  struct Embree;
  std::unique_ptr<Embree> rt_;
};

}  // namespace sm::sim
