// The Redis contract (reference-spec §1), the one place it is spelled: key and channel names and the
// JSON payloads of both directions, formatted and parsed. Used by gateway_redis, by the embedded
// simulator and by any other backend adapter. Degrees live at the tool boundary; Redis carries
// metres and radians. Every parser is strict: on error it returns nullopt and *error says what is
// wrong (the field and what it must be), so a bad payload is rejected with a reason, never guessed.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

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
inline constexpr int kMaxImageSide = 16384;

// Decimal ns string -> integer; nullopt if not all digits (or too long for 64 bits).
std::optional<std::uint64_t> parse_stamp(const std::string& ts);

// ---------------------------------------------------------------- agent -> backend

struct PoseChange {
  double dx = 0, dy = 0, dz = 0, dpitch = 0, droll = 0, dyaw = 0;  // m, rad
  std::string timestamp;
};
struct AbsolutePose {
  std::optional<double> x, y, z, pitch, roll, yaw;
  std::string timestamp;
};

// A JSON object whose listed fields, when present, are finite numbers. Missing fields are 0 (pose
// change) or unchanged (pose).
std::optional<PoseChange> parse_pose_change(const std::string& payload, std::string* error);
std::optional<AbsolutePose> parse_pose(const std::string& payload, std::string* error);
std::optional<double> parse_exposure(const std::string& payload, std::string* error);

std::string pose_change_message(const PoseChange& c);

// SpaceMind's extension for the lab, not in the reference's contract: the operator's emergency
// stop, PUBLISHed on kStopChannel as {"engaged": true|false, "reason": "...", "timestamp": "<ns>"}.
// engaged=true: the backend stops at once, drops every queued motion and ignores motion until a
// message with engaged=false. The reference's AGV executor does not subscribe to it (it blocks while
// it moves); a lab that flies it must add the subscription or keep a hand on the robot's own stop.
inline constexpr const char* kStopChannel = "topic.stop";
struct Stop {
  bool engaged = true;
  std::string reason;
  std::string timestamp;  // decimal ns on the sender's clock, when the stop was engaged
};
std::string stop_message(const Stop& s);
std::optional<Stop> parse_stop(const std::string& payload, std::string* error);
std::string exposure_message(double ev, const std::string& timestamp);
std::string pose_message(const AbsolutePose& p);

// ---------------------------------------------------------------- backend -> agent

// Image and segmentation messages share one schema: {name, timestamp, width, height, data (base64 PNG)}.
struct ImageMessage {
  std::string name;
  std::uint64_t stamp_ns = 0;
  int width = 0, height = 0;
  std::vector<std::uint8_t> png;  // the decoded PNG file
};
std::string image_message(const std::string& name, std::uint64_t stamp_ns, int width, int height, const std::vector<std::uint8_t>& png);
// timestamp: a decimal ns string (or an unsigned integer); width/height: integers 1..16384 that
// match the PNG's own header; data: strict base64 of a PNG file.
std::optional<ImageMessage> parse_image_message(const std::string& payload, std::string* error);

// {timestamp, points: [x0,y0,z0,...] (m, camera frame), total_points, + the lab robot's LaserScan
// fields angle_min, angle_max, angle_increment (rad), range_min, range_max (m)}.
struct LidarMessage {
  std::uint64_t stamp_ns = 0;
  std::vector<float> xyz;
  std::uint32_t total_points = 0;
  bool has_scan_fields = false;  // the five LaserScan fields below are present
  float angle_min = 0, angle_max = 0, angle_increment = 0, range_min = 0, range_max = 0;
};
std::string lidar_message(const LidarMessage& m);  // coordinates rounded to the millimetre
std::optional<LidarMessage> parse_lidar_message(const std::string& payload, std::string* error);

// The frame a backend writes latest_lidar_data in: a contract option per backend, stated in the
// deployment (gateway_redis's lidar_frame). Body: SpaceMind's camera/body frame, x forward, y right,
// z down (sm-sim's airsim and threejs flavours, AirSim's SensorLocalFrame, the Three.js bridge).
// Rep103: ROS's base frame, x forward, y left, z up (the lab robot's LaserScan bridge, and sm-sim's
// agv flavour, which writes what that bridge writes). Everything past gateway_redis is in Body.
enum class LidarFrame { Body, Rep103 };
// "body" or "rep103"; nullopt for anything else.
std::optional<LidarFrame> parse_lidar_frame(const std::string& name);
const char* lidar_frame_name(LidarFrame f);
// m re-expressed from one frame in the other. Body <-> REP-103 is a half turn about x: y and z change
// sign, and so does an angle about z (a scan's [angle_min, angle_max] becomes [-angle_max, -angle_min]).
LidarMessage lidar_in_frame(LidarMessage m, LidarFrame from, LidarFrame to);

// latest_pose_truth: hidden truth, for the referee only. relative_position and
// service_spacecraft_pose.position are required (the reference backends all give them); the rest is
// optional, and SpaceMind's own backends add the geometry the reference could not give.
struct Vec3 {
  double x = 0, y = 0, z = 0;
};
struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};
struct Rpy {
  double pitch = 0, roll = 0, yaw = 0;
};
struct PoseTruth {
  std::uint64_t stamp_ns = 0;
  Vec3 relative_position;          // target origin in the camera frame, m
  std::optional<double> distance;  // |relative_position| (computed when absent)
  std::optional<double> azimuth_deg, elevation_deg;
  Vec3 servicer_position;  // servicer body centre, world frame, m
  std::optional<Quat> servicer_orientation;
  std::optional<Rpy> servicer_attitude;  // rad
  std::optional<Vec3> velocity_world_mps;
  std::optional<Rpy> angular_velocity_rad_s;
  std::optional<Vec3> camera_position, camera_forward, camera_up;
  // SpaceMind extras
  std::string target_name;
  std::optional<Quat> target_attitude;
  std::optional<double> surface_distance_m, body_surface_distance_m;  // camera / body centre to surface
  std::optional<bool> collision;                                      // contact since the last capture
  std::optional<long> collision_count;                                // contacts since the start
  std::optional<double> delta_v_used_mps, sim_time_s, exposure_value;

  double range() const;  // distance, or |relative_position| when the backend gave none
};
// Rounded as the reference's simulators round: positions 3 dp, angles 4 dp, azimuth/elevation 1 dp.
std::string pose_truth_message(const PoseTruth& t);
std::optional<PoseTruth> parse_pose_truth(const std::string& payload, std::string* error);

// SpaceMind's extension, not in the reference's contract: a scene reset, so that a simulated
// backend runs episode after episode without a restart (warm episodes). Who asks PUBLISHes a
// SceneReset on kSceneResetChannel; the backend rebuilds its scene from the options (its own
// command-line options, e.g. {"--satellite", "IBEX", "--condition", "C2"}), deletes the latest_*
// keys and answers with RPUSH on kSceneResetReplyPrefix + id (the asker BLPOPs it; it expires after
// 60 s). A backend without the extension never answers: the asker times out and says so.
inline constexpr const char* kSceneResetChannel = "spacemind.scene_reset";
inline constexpr const char* kSceneResetReplyPrefix = "spacemind.scene_reset.reply.";
struct SceneReset {
  std::string id;                 // unique per request: [A-Za-z0-9_.-]{1,64}
  std::vector<std::string> argv;  // the backend's options, as on its command line
};
struct SceneResetReply {
  bool ok = false;
  std::string error;           // why not, when !ok
  std::uint64_t stamp_ns = 0;  // the reset: every capture of the new scene is stamped after it
};
std::string scene_reset_message(const SceneReset& r);
std::optional<SceneReset> parse_scene_reset(const std::string& payload, std::string* error);
std::string scene_reset_reply_message(const SceneResetReply& r);
std::optional<SceneResetReply> parse_scene_reset_reply(const std::string& payload, std::string* error);

}  // namespace sm::contract
