#include "safety_limits.hpp"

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
  if (unit_ == Unit::Metres) return d.norm();
  return std::nullopt;
}

void DeltaVLedger::record(std::uint64_t command_id, double cost, std::uint64_t sent_stamp_ns) {
  used_ += cost;
  last_step_ = cost;
  last_command_id_ = command_id;
  last_command_stamp_ns_ = sent_stamp_ns;
  ++motions_;
}

std::optional<std::string> SafetyLimits::check_translation(const Vec& d, const std::optional<lidar::Summary>& scan,
                                                           const DeltaVLedger& ledger) const {
  const double norm = d.norm();
  const double max_t = limits_.max_translation_m;
  if (norm > max_t)
    return fmt("Refused: a translation of %.2f m exceeds the %.2f m limit per step; split it into moves of at most "
               "%.2f m.", norm, max_t, max_t);
  if (scan && scan->nearest_m) {
    // Distance from the camera's new position to the nearest surface point seen by the LiDAR.
    const lidar::Point& p = scan->nearest;
    const double after = Vec{p.x - d.x, p.y - d.y, p.z - d.z}.norm();
    const double now = *scan->nearest_m;
    if (after < limits_.keep_out_m && after < now)
      return fmt("Refused: this move would leave %.2f m to the nearest surface (LiDAR now %.2f m), inside the %.2f m "
                 "keep-out; move less towards the target.", after, now, limits_.keep_out_m);
  }
  if (ledger.budget() > 0) {
    const auto cost = ledger.predicted_cost(d);
    if (cost && ledger.used() + *cost > ledger.budget())
      return fmt("Refused: this %.2f m move would exceed the delta-v budget (%.2f of %.2f m used); finish with what "
                 "remains or terminate.", *cost, ledger.used(), ledger.budget());
    if (!cost && ledger.used() >= ledger.budget())
      return fmt("Refused: the delta-v budget is spent (%.3f of %.3f m/s used); terminate.", ledger.used(), ledger.budget());
  }
  return std::nullopt;
}

std::optional<std::string> SafetyLimits::check_rotation(const Vec& r) const {
  const double lim = limits_.max_rotation_deg;
  for (double a : {r.x, r.y, r.z})
    if (std::abs(a) > lim)
      return fmt("Refused: a rotation of %.1f deg exceeds the %.1f deg limit per step about each axis; turn in smaller steps.", a, lim);
  return std::nullopt;
}

std::optional<std::string> SafetyLimits::check_exposure(double ev) const {
  if (ev < limits_.exposure_min_ev || ev > limits_.exposure_max_ev)
    return fmt("Refused: exposure %.2f EV is outside %.1f..%.1f EV.", ev, limits_.exposure_min_ev, limits_.exposure_max_ev);
  return std::nullopt;
}

}  // namespace sm::control
