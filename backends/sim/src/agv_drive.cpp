#include "agv_drive.hpp"

#include <algorithm>

#include "spacemind/sim/frames.hpp"

namespace sm::sim_main {

using sim::rad;
using sim::Vec3;

void AgvDrive::queue(double dx, double dy, double dyaw_rad, const AgvParams& p) {
  motion::Speeds speeds{std::max(1e-3, p.speeds.linear_mps), std::max(1e-3, p.speeds.angular_degps), p.speeds.settle_s};
  const double v = speeds.linear_mps, w = rad(speeds.angular_degps), settle = speeds.settle_s;
  const double alpha = rad(p.angular_accel_degps2);
  const double drift = p.drift, creep = rad(p.heading_drift_deg_per_m);
  auto scale = [&] { return drift > 0 ? 1.0 + std::clamp(odometry_noise_(rng_) * drift, -3 * drift, 3 * drift) : 1.0; };
  const double linear_ramp = p.accel_mps2 > 0 ? v / p.accel_mps2 : 0, angular_ramp = alpha > 0 ? w / alpha : 0;
  if (p.latency_s > 0) legs_.push_back(Leg{Vec3::Zero(), 0, 0, p.latency_s});  // the command reaching the wheels: nothing moves yet
  for (const auto& l : motion::plan(dx, dy, dyaw_rad, speeds)) {
    switch (l.axis) {
      case motion::Axis::X: legs_.push_back(Leg{Vec3(l.amount, 0, 0), 0, l.duration_s, settle, linear_ramp, scale(), creep}); break;
      case motion::Axis::Y: legs_.push_back(Leg{Vec3(0, l.amount, 0), 0, l.duration_s, settle, linear_ramp, scale(), creep}); break;
      case motion::Axis::Yaw: legs_.push_back(Leg{Vec3::Zero(), l.amount, l.duration_s, settle, angular_ramp, scale(), 0}); break;
    }
  }
}

void AgvDrive::advance(Clock::time_point now, sim::Simulator& sim) {
  double dt = clock_ ? std::chrono::duration<double>(now - *clock_).count() : 0.0;
  clock_ = now;
  while (dt > 1e-9 && !legs_.empty()) {
    Leg& leg = legs_.front();
    const double h = std::min(dt, 1e-3);
    const double target = leg.t < leg.duration ? 1.0 : 0.0;
    const double u1 =
        leg.ramp_s > 0 ? (target > leg.u ? std::min(target, leg.u + h / leg.ramp_s) : std::max(target, leg.u - h / leg.ramp_s)) : target;
    const double frac = leg.duration > 0 ? 0.5 * (leg.u + u1) * h / leg.duration : 0.0;  // of the commanded leg, this slice
    if (frac > 0 && leg.moving()) {
      const Vec3 move = leg.d * (frac * leg.scale);
      sim.pose_change(move, sim::Euler{0, 0, leg.dyaw * frac * leg.scale + leg.heading_drift * move.norm()});
    }
    leg.u = u1;
    leg.t += h;
    dt -= h;
    if (leg.done()) legs_.pop_front();
  }
  if (dt > 0) sim.advance(dt);
}

double AgvDrive::brake() {
  if (legs_.empty()) return 0;
  Leg& leg = legs_.front();
  leg.duration = std::min(leg.duration, leg.t);  // the wheels are told to stop now
  leg.settle = 0;
  const double coast_s = leg.u * leg.ramp_s;  // braking at the acceleration limit
  while (legs_.size() > 1) legs_.pop_back();
  if (!leg.moving()) legs_.clear();  // a latency leg: nothing had started
  return coast_s;
}

void AgvDrive::reset() {
  legs_.clear();
  clock_.reset();
}

}  // namespace sm::sim_main
