#include "leg_executor.hpp"

namespace sm::gateway_ros2 {

namespace {
LegExecutor::Clock::duration seconds(double s) {
  return std::chrono::duration_cast<LegExecutor::Clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

LegExecutor::LegExecutor(Sink sink, Finished finished, std::size_t max_queued)
    : sink_(std::move(sink)), finished_(std::move(finished)), max_queued_(max_queued), worker_([this] { run(); }) {}

LegExecutor::~LegExecutor() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    running_ = false;
    ++generation_;
    if (moving_) sink_(Velocity{});
  }
  cv_.notify_all();
  worker_.join();
}

LegExecutor::Queued LegExecutor::enqueue(Motion m) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (engaged_) return Queued::Engaged;
    if (queue_.size() >= max_queued_) return Queued::Full;
    queue_.push_back(std::move(m));
  }
  cv_.notify_all();
  return Queued::Yes;
}

std::size_t LegExecutor::stop_now() { return cancel_all(true); }
std::size_t LegExecutor::cancel() { return cancel_all(false); }

std::size_t LegExecutor::cancel_all(bool latch) {
  std::vector<std::uint64_t> cancelled;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (latch) engaged_ = true;
    ++generation_;
    sink_(Velocity{});  // first: nothing else is worth a microsecond here
    if (moving_) cancelled.push_back(current_);
    for (const auto& m : queue_) cancelled.push_back(m.id);
    queue_.clear();
    moving_ = false;
  }
  cv_.notify_all();
  for (auto id : cancelled) finished_(id, false);
  return cancelled.size();
}

void LegExecutor::release() {
  std::lock_guard<std::mutex> lock(mu_);
  engaged_ = false;
}

bool LegExecutor::engaged() const {
  std::lock_guard<std::mutex> lock(mu_);
  return engaged_;
}

bool LegExecutor::wait_until(std::unique_lock<std::mutex>& lock, Clock::time_point until, std::uint64_t generation) {
  return !cv_.wait_until(lock, until, [&] { return generation_ != generation || !running_; });
}

void LegExecutor::run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (running_) {
    cv_.wait(lock, [&] { return !queue_.empty() || !running_; });
    if (!running_) break;
    Motion m = std::move(queue_.front());
    queue_.pop_front();
    const std::uint64_t generation = generation_;
    moving_ = true;
    current_ = m.id;
    const auto period = seconds(1.0 / m.rate_hz);
    bool ok = true;
    auto stop_and_settle = [&] {
      sink_(Velocity{});
      ok = wait_until(lock, Clock::now() + seconds(m.settle_s), generation);
    };
    for (const Leg& leg : m.legs) {
      const auto start = Clock::now(), end = start + seconds(leg.duration_s);
      // the velocity on a fixed schedule from the leg's start (no drift), the stop at its end
      for (auto next = start; ok && next < end; next += period) {
        sink_(leg.velocity);
        ok = wait_until(lock, std::min(next + period, end), generation);
      }
      if (!ok) break;
      stop_and_settle();
      if (!ok) break;
    }
    if (ok && m.legs.empty()) stop_and_settle();
    if (!ok) continue;  // stop_now() sent the zero velocity and reported the motion
    moving_ = false;
    lock.unlock();
    finished_(m.id, true);
    lock.lock();
  }
}

}  // namespace sm::gateway_ros2
