// The Redis contract (reference-spec §1): key and channel names and the JSON payloads of both
// directions. Degrees live at the tool boundary; Redis carries metres and radians.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::contract {

// Channels are never prefixed; keys may carry a prefix (the lab robot's bridge uses "agv_test:").
inline constexpr const char* kPoseChangeChannel = "topic.pose_change";
inline constexpr const char* kPoseChannel = "topic.pose";
inline constexpr const char* kExposureChannel = "topic.exposure";
inline constexpr const char* kImageChannel = "topic.img";
inline constexpr const char* kImageKey = "latest_image_data";
inline constexpr const char* kSegmentationKey = "latest_segmentation_data";
inline constexpr const char* kLidarKey = "latest_lidar_data";
inline constexpr const char* kPoseTruthKey = "latest_pose_truth";

// JSON of an image or segmentation message: {name, timestamp, width, height, data (base64 PNG)}.
std::string image_message(const std::string& name, std::uint64_t stamp_ns, int width, int height,
                          const std::vector<std::uint8_t>& png);

struct PoseChange {
  double dx = 0, dy = 0, dz = 0, dpitch = 0, droll = 0, dyaw = 0;  // m, rad
  std::string timestamp;
};
struct AbsolutePose {
  std::optional<double> x, y, z, pitch, roll, yaw;
  std::string timestamp;
};

// Strict parsers: a JSON object whose listed fields, when present, are finite numbers. Missing
// fields are 0 (pose change) or unchanged (pose). On error: nullopt and *error says what is wrong.
std::optional<PoseChange> parse_pose_change(const std::string& payload, std::string* error);
std::optional<AbsolutePose> parse_pose(const std::string& payload, std::string* error);
std::optional<double> parse_exposure(const std::string& payload, std::string* error);

std::string pose_change_message(const PoseChange& c);
std::string exposure_message(double ev, const std::string& timestamp);
std::string pose_message(const AbsolutePose& p);

// Decimal ns string -> integer; nullopt if not all digits.
std::optional<std::uint64_t> parse_stamp(const std::string& ts);

}  // namespace sm::contract
