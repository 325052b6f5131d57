// Topic names: the one place they are spelled.
#pragma once

namespace sm::topics {
// sensors (gateway_redis -> flight)
inline constexpr const char* kImage = "sm/sensor/image";
inline constexpr const char* kSegmentation = "sm/sensor/segmentation";
inline constexpr const char* kLidar = "sm/sensor/lidar";
inline constexpr const char* kPoseTruth = "sm/referee/pose_truth";  // referee only
// commands (control -> gateway_redis)
inline constexpr const char* kPoseChange = "sm/cmd/pose_change";
inline constexpr const char* kAbsolutePose = "sm/cmd/pose";
inline constexpr const char* kExposure = "sm/cmd/exposure";
// agent records
inline constexpr const char* kToolService = "sm/agent/tool";  // request/reply pair: <name>/request, <name>/reply
inline constexpr const char* kStepRecord = "sm/agent/step";
inline constexpr const char* kSkillRoute = "sm/agent/skill_route";
inline constexpr const char* kEpisodeStatus = "sm/agent/episode";
inline constexpr const char* kMutationRecord = "sm/agent/mutation";
// housekeeping
inline constexpr const char* kHeartbeat = "sm/hk/heartbeat";
inline constexpr const char* kEvent = "sm/hk/event";
inline constexpr const char* kCommandService = "sm/hk/command";  // Command / CommandAck pair
inline constexpr const char* kTelemetry = "sm/hk/telemetry";
}  // namespace sm::topics
