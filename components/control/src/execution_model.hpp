// A streaming, unacknowledged robot (the lab AGV): it moves open-loop and never says it is done,
// and its camera streams all the time, so a frame that arrives after the command may show the
// robot mid-motion. Its executor is modelled from its deployment params, and a motion is complete
// only when a frame arrives after the modelled execution has elapsed, on this host's clock (the
// robot's clock may be off by seconds; its stamps are never compared with ours).
#pragma once

#include <optional>
#include <string>

#include "safety_limits.hpp"
#include "spacemind/motion/legs.hpp"

namespace sm::control {

// The lab robot's executor: its leg plan (libs/motion: forward, then lateral, then yaw, each at a
// fixed speed, stopped and settled after each leg) and the latency before it starts.
struct ExecutionModel {
  motion::Speeds speeds;   // control's exec_linear_mps, exec_angular_degps, exec_settle_s
  double latency_s = 0.1;  // command to first movement (transport, the executor's loop)
};

// Seconds from sending a motion until the robot has stopped after it: motion::modelled_duration_s of
// the plan of (dx, dy, dyaw); dz is no leg of a planar robot.
double modelled_execution_s(const ExecutionModel& m, const Vec& translation_m, double dyaw_deg);

// A planar robot moves in x, y and yaw only: the reason a motion with dz, dpitch or droll is
// refused (a message the model can act on), or nullopt when it has none.
std::optional<std::string> planar_problem(const Vec& translation_m, const Vec& rotation_deg);

// Operator in the loop (control's `approval` param): which motions wait for an operator's approval.
// each: every motion; translations: those that translate; none: no approval. A motion that moves
// nothing never waits (the executor only stops).
enum class Approval { None, Each, Translations };
Approval parse_approval(const std::string& text);  // throws std::invalid_argument naming the choices
bool needs_approval(Approval a, const Vec& translation_m, const Vec& rotation_deg);
// The motion in words for an operator: "dx +0.100 m, dyaw +5.0 deg" ("no motion" when all zero).
std::string motion_summary(const Vec& translation_m, const Vec& rotation_deg);

}  // namespace sm::control
