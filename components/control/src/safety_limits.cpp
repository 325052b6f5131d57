#include "safety_limits.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace sm::control {

namespace {
std::string fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}
}  // namespace

double Vec::norm() const { return std::sqrt(x * x + y * y + z * z); }

std::optional<double> DeltaVLedger::predicted_cost(const Vec& d) const {
  if (unit_ == Unit::Metres) return metric_ == Metric::L1 ? std::abs(d.x) + std::abs(d.y) + std::abs(d.z) : d.norm();
  return std::nullopt;
}

void DeltaVLedger::record(std::uint64_t command_id, double cost, std::uint64_t sent_stamp_ns) {
  used_ += cost;
  last_step_ = cost;
  last_command_id_ = command_id;
  last_command_stamp_ns_ = sent_stamp_ns;
  ++motions_;
}

namespace {
// Distance from point p to the segment from the origin to d.
double to_segment(double px, double py, double pz, const Vec& d) {
  const double dd = d.x * d.x + d.y * d.y + d.z * d.z;
  double t = dd > 0 ? (px * d.x + py * d.y + pz * d.z) / dd : 0;
  t = std::clamp(t, 0.0, 1.0);
  return Vec{px - t * d.x, py - t * d.y, pz - t * d.z}.norm();
}
}  // namespace

std::optional<std::string> SafetyLimits::check_translation(const Vec& d, const Scan* scan, const DeltaVLedger& ledger) const {
  const double norm = d.norm();
  const double max_t = limits_.max_translation_m;
  if (!std::isfinite(norm)) return std::string("Refused: the translation is not a finite number.");
  if (limits_.reference_envelope) return check_budget(d, ledger);
  if (norm > max_t)
    return fmt(
        "Refused: a translation of %.2f m exceeds the %.2f m limit per step; split it into moves of at most "
        "%.2f m.",
        norm, max_t, max_t);
  // The camera's path (the origin to d, in the camera frame) against every return.
  double clearance_now = INFINITY, clearance_path = INFINITY;
  std::size_t returns = 0;
  if (scan && scan->fresh)
    for (std::size_t i = 0; i + 2 < scan->xyz.size(); i += 3) {
      const double x = scan->xyz[i], y = scan->xyz[i + 1], z = scan->xyz[i + 2];
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || (x == 0 && y == 0 && z == 0)) continue;
      ++returns;
      clearance_now = std::min(clearance_now, Vec{x, y, z}.norm());
      clearance_path = std::min(clearance_path, to_segment(x, y, z, d));
    }
  if (returns == 0 && norm > limits_.blind_step_m)
    return fmt(
        "Refused: no fresh LiDAR scan with returns since the last move, so the keep-out cannot be checked; translate "
        "at most %.2f m until a scan arrives (or turn to bring the target into the LiDAR's view).",
        limits_.blind_step_m);
  if (returns > 0 && clearance_path < limits_.keep_out_m && clearance_path < clearance_now)
    return fmt(
        "Refused: this move would bring the camera inside the %.2f m keep-out distance of the target's surface on its "
        "way; move less towards the target.",
        limits_.keep_out_m);
  return check_budget(d, ledger);
}

std::optional<std::string> SafetyLimits::check_budget(const Vec& d, const DeltaVLedger& ledger) const {
  if (ledger.budget() > 0 && limits_.budget_refuses) {
    const auto cost = ledger.predicted_cost(d);
    if (cost && ledger.used() + *cost > ledger.budget())
      return fmt(
          "Refused: this %.2f m move would exceed the delta-v budget (%.2f of %.2f m used); finish with what "
          "remains or terminate.",
          *cost, ledger.used(), ledger.budget());
    if (!cost && ledger.used() >= ledger.budget())
      return fmt("Refused: the delta-v budget is spent (%.3f of %.3f m/s used); terminate.", ledger.used(), ledger.budget());
  }
  return std::nullopt;
}

double SafetyLimits::combined_angle_deg(const Vec& deg) {
  const double k = M_PI / 180.0;
  const double p = deg.x * k, r = deg.y * k, y = deg.z * k;  // pitch about y, roll about x, yaw about z
  // trace of Rz(yaw) Ry(pitch) Rx(roll)
  const double trace =
      std::cos(y) * std::cos(p) + (std::sin(y) * std::sin(p) * std::sin(r) + std::cos(y) * std::cos(r)) + std::cos(p) * std::cos(r);
  return std::acos(std::clamp((trace - 1) / 2, -1.0, 1.0)) / k;
}

std::optional<std::string> SafetyLimits::check_rotation(const Vec& r) const {
  const double lim = limits_.max_rotation_deg;
  if (!std::isfinite(r.x) || !std::isfinite(r.y) || !std::isfinite(r.z))
    return std::string("Refused: the rotation is not a finite number.");
  if (limits_.reference_envelope) return std::nullopt;
  // Each axis first: the combined angle is that of the attitude reached, so a 720 deg yaw (two
  // full turns, back where it started) would pass as 0 deg.
  for (double a : {r.x, r.y, r.z})
    if (std::fabs(a) > lim + 1e-9)
      return fmt("Refused: a turn of %.1f deg about one axis is over the %.1f deg limit per step; turn in smaller steps.", a, lim);
  const double angle = combined_angle_deg(r);
  if (angle > lim + 1e-9)
    return fmt("Refused: this turn is %.1f deg in all (its axes combined), over the %.1f deg limit per step; turn in smaller steps.", angle,
               lim);
  return std::nullopt;
}

std::optional<std::string> SafetyLimits::check_exposure(double ev) const {
  if (ev < limits_.exposure_min_ev || ev > limits_.exposure_max_ev)
    return fmt("Refused: exposure %.2f EV is outside %.1f..%.1f EV.", ev, limits_.exposure_min_ev, limits_.exposure_max_ev);
  return std::nullopt;
}

}  // namespace sm::control
