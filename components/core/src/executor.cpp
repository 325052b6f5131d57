#include "spacemind/core/executor.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>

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
  timers_.erase(std::remove_if(timers_.begin(), timers_.end(), [&](const Timer& t) { return t.id == timer_id; }), timers_.end());
}

void Executor::on_error(std::function<void(const std::string&)> handler) {
  std::lock_guard<std::mutex> l(mu_);
  on_error_ = std::move(handler);
}

namespace {
void run_guarded(const std::function<void()>& t, const std::function<void(const std::string&)>& on_error) {
  std::string what;
  try {
    t();
    return;
  } catch (const std::exception& e) { what = e.what(); } catch (...) {
    what = "an exception that is not a std::exception";
  }
  if (on_error) {
    try {
      on_error(what);
      return;
    } catch (...) {}
  }
  std::fprintf(stderr, "task failed: %s\n", what.c_str());
}
}  // namespace

void Executor::guarded(const Task& t) {
  std::function<void(const std::string&)> handler;
  {
    std::lock_guard<std::mutex> l(mu_);
    handler = on_error_;
  }
  run_guarded(t, handler);
}

void Executor::run() {
  std::unique_lock<std::mutex> l(mu_);
  while (!stopping_) {
    if (!queue_.empty()) {
      Task t = std::move(queue_.front());
      queue_.pop_front();
      l.unlock();
      guarded(t);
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
      guarded(copy);
      l.lock();
      continue;
    }
    if (due)
      cv_.wait_until(l, due->next);
    else
      cv_.wait(l);
  }
}

WorkerPool::WorkerPool(unsigned threads, std::size_t max_queued) : max_queued_(max_queued) {
  for (unsigned i = 0; i < std::max(1u, threads); ++i) threads_.emplace_back([this] { run(); });
}

WorkerPool::~WorkerPool() { stop(); }

bool WorkerPool::post(Task task) {
  {
    std::lock_guard<std::mutex> l(mu_);
    if (stopping_ || queue_.size() >= max_queued_) return false;
    queue_.push_back(std::move(task));
  }
  cv_.notify_one();
  return true;
}

void WorkerPool::on_error(std::function<void(const std::string&)> handler) {
  std::lock_guard<std::mutex> l(mu_);
  on_error_ = std::move(handler);
}

void WorkerPool::stop() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stopping_ = true;
    queue_.clear();
  }
  cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable() && t.get_id() != std::this_thread::get_id()) t.join();
  threads_.clear();
}

void WorkerPool::run() {
  std::unique_lock<std::mutex> l(mu_);
  while (true) {
    cv_.wait(l, [this] { return stopping_ || !queue_.empty(); });
    if (stopping_) return;
    Task t = std::move(queue_.front());
    queue_.pop_front();
    auto handler = on_error_;
    l.unlock();
    run_guarded(t, handler);
    l.lock();
  }
}

}  // namespace sm
