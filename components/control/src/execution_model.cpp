#include "execution_model.hpp"

#include <cmath>
#include <cstdio>

namespace sm::control {

double modelled_execution_s(const ExecutionModel& m, const Vec& d, double dyaw_deg) {
  double t = m.latency_s;
  int legs = 0;
  if (d.x != 0) t += std::abs(d.x) / m.linear_mps, ++legs;
  if (d.y != 0) t += std::abs(d.y) / m.linear_mps, ++legs;
  if (dyaw_deg != 0) t += std::abs(dyaw_deg) / m.angular_degps, ++legs;
  return t + m.settle_s * (legs == 0 ? 1 : legs);
}

std::optional<std::string> planar_problem(const Vec& d, const Vec& r) {
  if (d.z == 0 && r.x == 0 && r.y == 0) return std::nullopt;
  char b[320];
  std::snprintf(b, sizeof b,
                "Refused: this robot moves in the plane only (forward dx, lateral dy, yaw dyaw); it cannot execute "
                "dz=%.3f m, dpitch=%.3f deg, droll=%.3f deg. Nothing was sent. Send the motion again with dz, dpitch "
                "and droll set to 0.",
                d.z, r.x, r.y);
  return std::string(b);
}

}  // namespace sm::control
