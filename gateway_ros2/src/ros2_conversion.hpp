// What gateway.Ros2 translates, as plain functions (no DDS): ROS 2 names to DDS names, ROS stamps to
// ours, camera frames to what sm::Image carries, LaserScan ranges to points in our camera frame, and
// a PoseChange to the timed Twist legs of the lab's executor. Frames: ROS (REP-103) x forward,
// y left, z up; ours x forward, y right, z down. So y and z change sign, and so does a yaw.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "spacemind/motion/legs.hpp"

namespace sm::gateway_ros2 {

// A ROS 2 topic name ("/scan", "camera/image_raw": the root namespace) as DDS carries it: "rt/scan".
// nullopt and *error for a name ROS 2 would refuse (empty, "//", a trailing "/", characters other
// than letters, digits, '_' and '/', a token starting with a digit).
std::optional<std::string> dds_topic_name(const std::string& ros_name, std::string* error);

// builtin_interfaces/Time as ns since the epoch; nullopt for a negative time or nanosec >= 1e9.
std::optional<std::uint64_t> stamp_ns(std::int32_t sec, std::uint32_t nanosec);

// A frame as sm::Image carries it.
struct Frame {
  std::uint32_t width = 0, height = 0;
  std::string encoding;    // "png", or raw "rgb8", "bgr8", "mono8"
  std::uint32_t step = 0;  // bytes per row, 0 for "png"
  std::vector<std::uint8_t> data;
};

// sensor_msgs/Image (rgb8, bgr8 or mono8; 8-bit so is_bigendian does not matter) -> a PNG when
// to_png (RGB or grey), else the pixels as they came. nullopt and *error for another encoding, a
// zero size, step < width * channels, or data whose size is not step * height.
std::optional<Frame> convert_raw_image(const std::string& encoding, std::uint32_t width, std::uint32_t height, std::uint32_t step,
                                       const std::vector<std::uint8_t>& data, bool to_png, std::string* error);

// sensor_msgs/CompressedImage, recognised by its bytes (the format string varies: "png", "jpeg",
// image_transport's "bgr8; jpeg compressed bgr8"): a PNG passes as it came when to_png, a JPEG is
// decoded and PNG-encoded; with to_png false both are decoded to rgb8. nullopt and *error for
// anything else or a file that does not decode.
std::optional<Frame> convert_compressed_image(const std::string& format, const std::vector<std::uint8_t>& data, bool to_png,
                                              std::string* error);

// LaserScan ranges -> points in our frame: the i-th range r at a = angle_min + i * angle_increment
// (counter-clockwise from x about z up) is (r cos a, -r sin a, 0). Ranges that are not finite or lie
// outside [range_min, range_max] are dropped (no return). The scan's angles in our frame (positive
// to the right): [-angle_max, -angle_min].
struct ScanPoints {
  std::vector<float> xyz;  // x0, y0, z0, x1, ...
  std::uint32_t dropped = 0;
  float angle_min = 0, angle_max = 0, angle_increment = 0;
};
ScanPoints scan_to_points(float angle_min, float angle_max, float angle_increment, float range_min, float range_max,
                          const std::vector<float>& ranges);

// A velocity in ROS's base frame (REP-103): m/s and rad/s.
struct Velocity {
  double vx = 0, vy = 0, wz = 0;
  bool zero() const { return vx == 0 && vy == 0 && wz == 0; }
};

// One leg of a motion: a constant velocity held for duration_s, then a stop.
struct Leg {
  const char* axis = "";  // "dx", "dy" or "dyaw"
  Velocity velocity;
  double duration_s = 0;
};

// A PoseChange (our body frame: m, rad; dyaw > 0 turns right) as the legs of motion::plan (the one
// plan control models and the AGV emulator executes), each as its REP-103 velocity: dx forward at
// linear_mps, dy (> 0 right: ROS -y), dyaw (> 0 right: ROS -z) at angular_degps; a zero motion has
// no leg (a stop only).
std::vector<Leg> plan_legs(double dx_m, double dy_m, double dyaw_rad, const motion::Speeds& speeds);

}  // namespace sm::gateway_ros2
