// The one summary of a LiDAR scan, used by the prompt's LiDAR block, perception's lidar_info, memory
// (through the step's range) and control's keep-out check. Points are in the camera frame (x
// forward, y right, z down, metres); non-finite and all-zero points ("no return") are skipped.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace sm::lidar {

struct Point {
  double x = 0, y = 0, z = 0;
  double norm() const;
};

struct Summary {
  std::size_t points = 0;           // returns counted
  std::optional<double> nearest_m;  // range of the nearest return; nullopt when there is none
  Point nearest;                    // the nearest return itself
  Point centre, min, max;           // mean and bounds of the returns (zero when there are none)
  bool empty() const { return points == 0; }
};

Summary summarize(const float* xyz, std::size_t floats);
inline Summary summarize(const std::vector<float>& xyz) { return summarize(xyz.data(), xyz.size()); }

// The one text of a summary, in the two forms the reference gives the model (3 decimals):
//   Tool:    lidar_info's answer, "LiDAR: N points | nearest surface distance=D.DDDm | center x=..,
//            y=.., z=..m | min x=..m | max x=..m" ("LiDAR: No point cloud. Target may be out of FOV."
//            without returns);
//   Passive: the prompt's sensor block, "[Sensor] LiDAR: ..." with min and max as x, y, z
//            ("[Sensor] LiDAR: No point cloud. Target may be out of FOV or range." without).
enum class TextForm { Tool, Passive };
std::string text(const Summary& s, TextForm form);

}  // namespace sm::lidar
