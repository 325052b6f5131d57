// Runs motions as timed velocity legs on a worker thread of its own, one motion at a time in the
// order they came, with a latched emergency stop. No DDS: the velocities go to a sink (the Twist
// writer). Each leg's velocity is sent at a fixed rate for the leg's duration on the steady clock,
// then a zero velocity, then the settle time; a motion without legs is a zero velocity and a settle.
// The sink is only ever called with the executor's lock held, so calls never overlap and nothing
// non-zero can follow the zero velocity of stop_now().
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "ros2_conversion.hpp"

namespace sm::gateway_ros2 {

class LegExecutor {
 public:
  using Clock = std::chrono::steady_clock;
  using Sink = std::function<void(const Velocity&)>;
  // A motion left the executor: completed (every leg and settle ran) or cancelled by a stop.
  using Finished = std::function<void(std::uint64_t id, bool completed)>;

  struct Motion {
    std::uint64_t id = 0;
    std::vector<Leg> legs;
    double rate_hz = 20;    // how often a leg's velocity is sent
    double settle_s = 0.2;  // after each leg's stop (after the stop of a motion without legs)
  };
  enum class Queued { Yes, Engaged, Full };

  LegExecutor(Sink sink, Finished finished, std::size_t max_queued);
  // Stops the worker; a zero velocity when a motion was running.
  ~LegExecutor();
  LegExecutor(const LegExecutor&) = delete;
  LegExecutor& operator=(const LegExecutor&) = delete;

  // Queues a motion behind the running one. Engaged while the stop is engaged; Full when
  // max_queued motions already wait.
  Queued enqueue(Motion m);
  // The emergency stop: cancels the running leg and every queued motion, sends a zero velocity
  // before it returns, and refuses motions until release(). Returns how many it cancelled.
  std::size_t stop_now();
  void release();
  // The same without the latch (the component going down): motions are accepted afterwards.
  std::size_t cancel();
  bool engaged() const;

 private:
  void run();
  std::size_t cancel_all(bool latch);
  // Waits until `until` or a stop; false when the motion was cancelled (or the executor stops).
  bool wait_until(std::unique_lock<std::mutex>& lock, Clock::time_point until, std::uint64_t generation);

  Sink sink_;
  Finished finished_;
  const std::size_t max_queued_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Motion> queue_;
  bool running_ = true;
  bool engaged_ = false;
  bool moving_ = false;  // a motion is under way (its id in current_)
  std::uint64_t current_ = 0;
  std::uint64_t generation_ = 0;  // bumped by every stop: a running motion sees it and ends
  std::thread worker_;            // last: starts once the rest is built
};

}  // namespace sm::gateway_ros2
