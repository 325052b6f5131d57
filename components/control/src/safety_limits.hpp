// Control's safety rules and its delta-v ledger, as plain classes (no DDS): every check a motion or
// an exposure command passes before control sends it, and the one count of what motions cost.
// A command that breaks a limit is refused with a message the model can act on; it is never clipped
// and never sent.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "spacemind/lidar/summary.hpp"

namespace sm::control {

struct Vec {
  double x = 0, y = 0, z = 0;
  double norm() const;
};

// The one delta-v figure of an episode. Kinematic backends: each executed translation costs its
// Euclidean length (m); rotations cost nothing. Orbital (Clohessy-Wiltshire) backends: each motion
// costs what the backend reports it spent (m/s).
class DeltaVLedger {
 public:
  enum class Unit { Metres, MetresPerSecond };
  // How a translation costs in metres: Euclidean (spacemind) or |dx|+|dy|+|dz| of the commanded
  // values (the paper's delta-v proxy, as the reference counts it).
  enum class Metric { Euclidean, L1 };
  explicit DeltaVLedger(Unit unit = Unit::Metres, double budget = 0, Metric metric = Metric::Euclidean)
      : unit_(unit), budget_(budget), metric_(metric) {}

  Unit unit() const { return unit_; }
  const char* unit_name() const { return unit_ == Unit::Metres ? "m" : "m/s"; }
  Metric metric() const { return metric_; }
  double used() const { return used_; }
  double budget() const { return budget_; }  // 0 = none
  unsigned motions() const { return motions_; }
  std::uint64_t last_command_id() const { return last_command_id_; }
  std::uint64_t last_command_stamp_ns() const { return last_command_stamp_ns_; }
  double last_step() const { return last_step_; }

  // What a translation will cost, when it can be known before it is sent (kinematic); nullopt for
  // orbital backends, whose cost is reported after the motion.
  std::optional<double> predicted_cost(const Vec& translation) const;
  void record(std::uint64_t command_id, double cost, std::uint64_t sent_stamp_ns = 0);
  void reset() { *this = DeltaVLedger(unit_, budget_, metric_); }

 private:
  Unit unit_;
  double budget_;
  Metric metric_;
  double used_ = 0, last_step_ = 0;
  unsigned motions_ = 0;
  std::uint64_t last_command_id_ = 0, last_command_stamp_ns_ = 0;
};

struct Limits {
  double max_translation_m = 3.0;  // per step, Euclidean
  double max_rotation_deg = 45.0;  // per step, the combined angle of the three axes
  double keep_out_m = 1.0;         // closest allowed distance of the camera's path to any LiDAR return
  double exposure_min_ev = -3.0, exposure_max_ev = 3.0;
  double blind_step_m = 0.25;  // the longest translation allowed without a fresh scan with returns
  // spacemind: a translation that would exceed the delta-v budget is refused before it is sent;
  // paper: it is sent, and the episode ends as delta_v_exceeded after it (the agent's check)
  bool budget_refuses = true;
  // paper, on a simulator only: the reference's envelope, which is none (no step limit, no keep-out,
  // no blind-step limit, no rotation limit; a command must still be finite), so the overshoots and
  // collisions the paper counts can happen and the referee judges them from geometry
  bool reference_envelope = false;
};

// The LiDAR returns control checks a translation against (camera frame, m), and whether they were
// taken after the last motion (a scan from before it says nothing about where the camera is now).
struct Scan {
  std::vector<float> xyz;
  bool fresh = false;
};

class SafetyLimits {
 public:
  explicit SafetyLimits(Limits limits) : limits_(limits) {}
  const Limits& limits() const { return limits_; }

  // A body-frame translation (m), given the latest LiDAR scan and the ledger. Fails closed: without
  // a fresh scan with returns only a blind step is allowed; with one, the whole swept path is
  // checked against every return. nullopt: allowed; else why not, worded for the model (no LiDAR
  // figure in it: a vision-only profile must not learn ranges from a refusal).
  std::optional<std::string> check_translation(const Vec& d, const Scan* scan, const DeltaVLedger& ledger) const;
  // A body-frame rotation (degrees: pitch, roll, yaw), limited by its combined angle.
  std::optional<std::string> check_rotation(const Vec& deg) const;
  // The angle (deg) of the rotation R = Rz(yaw) Ry(pitch) Rx(roll).
  static double combined_angle_deg(const Vec& deg);
  std::optional<std::string> check_exposure(double ev) const;

 private:
  std::optional<std::string> check_budget(const Vec& d, const DeltaVLedger& ledger) const;
  Limits limits_;
};

}  // namespace sm::control
