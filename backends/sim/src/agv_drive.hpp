// sm-sim's AGV: open-loop timed motion as the lab robot executes it. A motion is planned into legs
// (motion::plan: dx, then dy, then dyaw, the plan control models and gateway_ros2 streams); each leg
// commands the wheels at full speed for its duration, then stops, then settles. With an acceleration
// limit the speed ramps over `ramp_s` each way, so the robot coasts into the settle time and a leg
// shorter than the ramp falls short; each leg may carry an odometry error and a heading creep. The
// drive is integrated up to the time it is given, in steps of at most 1 ms, so the camera stream
// keeps running while the robot moves. No I/O: main.cpp feeds it commands, the clock and the e-stop.
#pragma once

#include <chrono>
#include <deque>
#include <optional>
#include <random>

#include "spacemind/motion/legs.hpp"
#include "spacemind/sim/simulator.hpp"

namespace sm::sim_main {

struct AgvParams {
  motion::Speeds speeds;
  double latency_s = 0;   // from the command to the wheels moving
  double accel_mps2 = 0;  // 0 = none (the wheels reach full speed at once)
  double angular_accel_degps2 = 0;
  double drift = 0;  // each leg's odometry error, 1 sigma, a fraction
  double heading_drift_deg_per_m = 0;
};

class AgvDrive {
 public:
  using Clock = std::chrono::steady_clock;
  explicit AgvDrive(std::mt19937::result_type seed) : rng_(seed) {}

  // Queues a motion's legs (dz, dpitch, droll are not the AGV's: the caller warns).
  void queue(double dx, double dy, double dyaw_rad, const AgvParams& p);
  // Moves the robot up to `now`; time the drive stands still passes in the simulator too.
  void advance(Clock::time_point now, sim::Simulator& sim);
  // The e-stop, after advance(now): the wheels are told to stop now and every queued leg is dropped.
  // Returns how long the robot coasts at its acceleration limit, s.
  double brake();
  // A new scene: nothing queued, the clock restarts.
  void reset();

 private:
  struct Leg {
    sim::Vec3 d = sim::Vec3::Zero();  // the commanded translation of the leg, m
    double dyaw = 0;                  // the commanded yaw, rad
    double duration = 0;
    double settle = 0;
    double ramp_s = 0;
    double scale = 1;          // what the wheels really do per commanded unit
    double heading_drift = 0;  // rad per metre driven
    double t = 0;              // time into the leg
    double u = 0;              // current speed, a fraction of full
    bool moving() const { return d.norm() > 0 || dyaw != 0; }
    bool done() const { return t >= duration && u <= 0 && t >= duration + settle - 1e-9; }
  };
  std::deque<Leg> legs_;
  std::optional<Clock::time_point> clock_;  // the motion is integrated up to here
  std::mt19937 rng_;                        // odometry errors, seeded by --seed
  std::normal_distribution<double> odometry_noise_{0.0, 1.0};
};

}  // namespace sm::sim_main
