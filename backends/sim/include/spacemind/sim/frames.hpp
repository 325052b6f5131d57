// Frames and rotations of the Redis contract (reference-spec §2):
//   world: NED-like, target at the origin; body: x forward (camera boresight), y right, z down;
//   camera/LiDAR: 1 m ahead of the body origin along body +x, same axes as the body.
//   Euler convention yaw (z) -> pitch (y) -> roll (x): R = Rz(yaw) * Ry(pitch) * Rx(roll).
//   dyaw > 0 turns right, dpitch > 0 noses up (a rotation about +y in a z-down frame), droll > 0 rolls right.
#pragma once

#include <Eigen/Geometry>

namespace sm::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

struct Euler {
  double pitch = 0, roll = 0, yaw = 0;  // rad
};

inline Quat quat_from_euler(const Euler& e) {
  return Quat(Eigen::AngleAxisd(e.yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(e.pitch, Vec3::UnitY()) *
              Eigen::AngleAxisd(e.roll, Vec3::UnitX()));
}

// Inverse of quat_from_euler; yaw and roll in (-pi, pi], pitch in [-pi/2, pi/2].
Euler euler_from_quat(const Quat& q);

struct Pose {
  Vec3 position = Vec3::Zero();         // world, m
  Quat orientation = Quat::Identity();  // world <- body
};

inline constexpr double kCameraOffsetM = 1.0;  // camera and LiDAR ahead of the body origin

inline Vec3 camera_position(const Pose& p) { return p.position + p.orientation * Vec3(kCameraOffsetM, 0, 0); }

// Applies a body-frame pose change as the AirSim bridge does: translation in the body frame before the
// rotation, rotation composed intrinsically (q' = q * dq).
Pose apply_pose_change(const Pose& p, const Vec3& d_body, const Euler& d_rot);

inline double deg(double rad) { return rad * 180.0 / M_PI; }
inline double rad(double deg) { return deg * M_PI / 180.0; }

}  // namespace sm::sim
