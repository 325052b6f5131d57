#include "spacemind/lidar/summary.hpp"

#include <cmath>
#include <cstdio>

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

std::string text(const Summary& s, TextForm form) {
  const bool tool = form == TextForm::Tool;
  if (!s.nearest_m)
    return tool ? "LiDAR: No point cloud. Target may be out of FOV." : "[Sensor] LiDAR: No point cloud. Target may be out of FOV or range.";
  char head[160], bounds[200];
  std::snprintf(head, sizeof head, "%sLiDAR: %zu points | nearest surface distance=%.3fm | center x=%.3f, y=%.3f, z=%.3fm | ",
                tool ? "" : "[Sensor] ", s.points, *s.nearest_m, s.centre.x, s.centre.y, s.centre.z);
  if (tool)
    std::snprintf(bounds, sizeof bounds, "min x=%.3fm | max x=%.3fm", s.min.x, s.max.x);
  else
    std::snprintf(bounds, sizeof bounds, "min x=%.3f, y=%.3f, z=%.3fm | max x=%.3f, y=%.3f, z=%.3fm", s.min.x, s.min.y, s.min.z, s.max.x,
                  s.max.y, s.max.z);
  return std::string(head) + bounds;
}

}  // namespace sm::lidar
