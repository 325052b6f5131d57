#include "spacemind/core/executor.hpp"

#include <algorithm>

namespace sm {

Executor::~Executor() { stop(); }

void Executor::start() {
  std::lock_guard<std::mutex> l(mu_);
  if (thread_.joinable()) return;
  stopping_ = false;
  thread_ = std::thread([this] { run(); });
}

void Executor::stop() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable() && !running_on_this_thread()) thread_.join();
}

bool Executor::running_on_this_thread() const { return std::this_thread::get_id() == thread_.get_id(); }

void Executor::post(Task task) {
  {
    std::lock_guard<std::mutex> l(mu_);
    if (stopping_) return;
    queue_.push_back(std::move(task));
  }
  cv_.notify_one();
}

std::uint64_t Executor::every(std::chrono::nanoseconds period, Task task) {
  std::uint64_t id;
  {
    std::lock_guard<std::mutex> l(mu_);
    id = next_id_++;
    timers_.push_back(Timer{id, period, Clock::now() + period, std::move(task)});
  }
  cv_.notify_one();
  return id;
}

void Executor::cancel(std::uint64_t timer_id) {
  std::lock_guard<std::mutex> l(mu_);
  timers_.erase(std::remove_if(timers_.begin(), timers_.end(), [&](const Timer& t) { return t.id == timer_id; }),
                timers_.end());
}

void Executor::run() {
  std::unique_lock<std::mutex> l(mu_);
  while (!stopping_) {
    if (!queue_.empty()) {
      Task t = std::move(queue_.front());
      queue_.pop_front();
      l.unlock();
      t();
      l.lock();
      continue;
    }
    auto now = Clock::now();
    Timer* due = nullptr;
    for (auto& t : timers_)
      if (!due || t.next < due->next) due = &t;
    if (due && due->next <= now) {
      // Skip missed periods instead of bursting to catch up.
      while (due->next <= now) due->next += due->period;
      Task copy = due->task;
      l.unlock();
      copy();
      l.lock();
      continue;
    }
    if (due) cv_.wait_until(l, due->next);
    else cv_.wait(l);
  }
}

}  // namespace sm
