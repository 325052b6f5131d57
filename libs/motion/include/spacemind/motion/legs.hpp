// The lab robot's motion executor as a plan: forward (dx), then lateral (dy), then yaw (dyaw), each
// at a fixed speed, then a stop and a settle (the reference's robot-side executor moves that way).
// One plan for everyone who needs it: control models when a motion is over (completion=timed),
// gateway_ros2 streams each leg as cmd_vel, sm-sim's AGV emulator executes it. Body frame: dx > 0
// forward, dy > 0 right, dyaw > 0 turns right (metres, radians).
#pragma once

#include <vector>

namespace sm::motion {

// The executor's defaults (the reference's lab executor): what control's exec_* params, the ROS 2
// adapter's leg speeds and the AGV emulator's --agv-* options start from.
inline constexpr double kLinearMps = 0.3;    // forward and lateral speed
inline constexpr double kAngularDegps = 16;  // yaw rate
inline constexpr double kSettleS = 0.2;      // standing still after each leg

struct Speeds {
  double linear_mps = kLinearMps;
  double angular_degps = kAngularDegps;
  double settle_s = kSettleS;
};

enum class Axis { X, Y, Yaw };
const char* axis_name(Axis a);  // "dx", "dy", "dyaw"

// One leg: the motion along one axis at full speed for duration_s, then a stop.
struct Leg {
  Axis axis = Axis::X;
  double amount = 0;      // signed: m (X, Y) or rad (Yaw)
  double duration_s = 0;  // |amount| / speed
  double direction() const { return amount > 0 ? 1.0 : -1.0; }
};

// The legs of a motion in execution order; a zero component has no leg, so a zero motion has none.
// Speeds must be positive.
std::vector<Leg> plan(double dx_m, double dy_m, double dyaw_rad, const Speeds& speeds);

// From sending a motion until the robot stands still after it: the latency, then each leg with its
// settle time; a motion with no leg takes the latency and one settle (the executor stops).
double modelled_duration_s(const std::vector<Leg>& legs, const Speeds& speeds, double latency_s);

}  // namespace sm::motion
