#include "spacemind/motion/legs.hpp"

#include <cmath>

namespace sm::motion {

const char* axis_name(Axis a) {
  switch (a) {
    case Axis::X: return "dx";
    case Axis::Y: return "dy";
    case Axis::Yaw: return "dyaw";
  }
  return "?";
}

std::vector<Leg> plan(double dx_m, double dy_m, double dyaw_rad, const Speeds& s) {
  std::vector<Leg> legs;
  if (dx_m != 0) legs.push_back({Axis::X, dx_m, std::abs(dx_m) / s.linear_mps});
  if (dy_m != 0) legs.push_back({Axis::Y, dy_m, std::abs(dy_m) / s.linear_mps});
  if (dyaw_rad != 0) legs.push_back({Axis::Yaw, dyaw_rad, std::abs(dyaw_rad) * 180.0 / M_PI / s.angular_degps});
  return legs;
}

double modelled_duration_s(const std::vector<Leg>& legs, const Speeds& s, double latency_s) {
  double t = latency_s;
  for (const auto& l : legs) t += l.duration_s + s.settle_s;
  return legs.empty() ? t + s.settle_s : t;
}

}  // namespace sm::motion
