#include "spacemind/sim/frames.hpp"

#include <cmath>

namespace sm::sim {

Euler euler_from_quat(const Quat& qin) {
  const Mat3 R = qin.normalized().toRotationMatrix();
  Euler e;
  // R = Rz(y) Ry(p) Rx(r): R(2,0) = -sin(p)
  e.pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  if (std::abs(R(2, 0)) < 1.0 - 1e-12) {
    e.roll = std::atan2(R(2, 1), R(2, 2));
    e.yaw = std::atan2(R(1, 0), R(0, 0));
  } else {  // gimbal lock: put everything in yaw
    e.roll = 0;
    e.yaw = std::atan2(-R(0, 1), R(1, 1));
  }
  return e;
}

Pose apply_pose_change(const Pose& p, const Vec3& d_body, const Euler& d_rot) {
  Pose out;
  out.position = p.position + p.orientation * d_body;
  out.orientation = (p.orientation * quat_from_euler(d_rot)).normalized();
  return out;
}

}  // namespace sm::sim
