// Topic names: the one place they are spelled.
#pragma once

#include <string>

namespace sm::topics {
// sensors (gateway_redis -> flight)
inline constexpr const char* kImage = "sm/sensor/image";
inline constexpr const char* kSegmentation = "sm/sensor/segmentation";
inline constexpr const char* kLidar = "sm/sensor/lidar";
inline constexpr const char* kFrameNotice = "sm/sensor/frame";      // FrameNotice: a frame exists (no pixels)
inline constexpr const char* kPropulsion = "sm/sensor/propulsion";  // PropulsionReport: the backend's delta-v
inline constexpr const char* kPoseTruth = "sm/referee/pose_truth";  // referee only
inline constexpr const char* kTargetEstimate = "sm/perception/target_estimate";
// commands (control -> gateway_redis)
inline constexpr const char* kPoseChange = "sm/cmd/pose_change";
inline constexpr const char* kAbsolutePose = "sm/cmd/pose";
inline constexpr const char* kExposure = "sm/cmd/exposure";
inline constexpr const char* kDeltaVLedger = "sm/control/delta_v";     // DeltaVLedger (control owns it)
inline constexpr const char* kMotionStop = "sm/control/stop";          // MotionStop: the latched e-stop (control owns it)
inline constexpr const char* kMotionApproval = "sm/control/approval";  // MotionApproval: motions waiting for the operator
// agent records
inline constexpr const char* kToolService = "sm/agent/tool";  // request/reply pair: <name>/request, <name>/reply
// Each tool-serving component answers MCP tools/list and tools/call on kToolService + "/" + its name.
inline std::string tool_backend_service(const std::string& component) { return std::string(kToolService) + "/" + component; }
inline constexpr const char* kStepRecord = "sm/agent/step";
inline constexpr const char* kSkillRoute = "sm/agent/skill_route";  // SkillRoute records
inline constexpr const char* kRouteService = "sm/agent/route";      // RouteRequest / SkillRoute pair
inline constexpr const char* kEpisodeStatus = "sm/agent/episode";
inline constexpr const char* kMutationRecord = "sm/agent/mutation";
inline constexpr const char* kMemoryService = "sm/agent/memory";    // MemoryRequest / MemoryContext pair
inline constexpr const char* kEpisodeResult = "sm/referee/result";  // EpisodeResult (referee)
// housekeeping
inline constexpr const char* kHeartbeat = "sm/hk/heartbeat";
inline constexpr const char* kEvent = "sm/hk/event";
inline constexpr const char* kCommandService = "sm/hk/command";  // Command / CommandAck pair
inline constexpr const char* kTelemetry = "sm/hk/telemetry";
}  // namespace sm::topics
