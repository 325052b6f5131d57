#include "spacemind/lidar/summary.hpp"

#include <cmath>

namespace sm::lidar {

double Point::norm() const { return std::sqrt(x * x + y * y + z * z); }

Summary summarize(const float* xyz, std::size_t floats) {
  Summary s;
  double sum[3] = {0, 0, 0};
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (std::size_t i = 0; i + 2 < floats; i += 3) {
    const double p[3] = {xyz[i], xyz[i + 1], xyz[i + 2]};
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    if (n == 0) continue;
    for (int k = 0; k < 3; ++k) {
      if (s.points == 0 || p[k] < lo[k]) lo[k] = p[k];
      if (s.points == 0 || p[k] > hi[k]) hi[k] = p[k];
      sum[k] += p[k];
    }
    if (!s.nearest_m || n < *s.nearest_m) s.nearest_m = n, s.nearest = Point{p[0], p[1], p[2]};
    ++s.points;
  }
  if (s.points) s.centre = Point{sum[0] / s.points, sum[1] / s.points, sum[2] / s.points};
  s.min = Point{lo[0], lo[1], lo[2]};
  s.max = Point{hi[0], hi[1], hi[2]};
  return s;
}

}  // namespace sm::lidar
