// A component's own thread: runs posted tasks and periodic timers one at a time, in order.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sm {

class Executor {
 public:
  using Task = std::function<void()>;
  using Clock = std::chrono::steady_clock;

  Executor() = default;
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  void start();
  // Stops after the task that is running; drops queued tasks. Safe to call from any thread except
  // the executor's own (then it only requests the stop).
  void stop();
  bool running_on_this_thread() const;

  void post(Task task);
  // Calls task every period, first after one period. Returns an id for cancel().
  std::uint64_t every(std::chrono::nanoseconds period, Task task);
  void cancel(std::uint64_t timer_id);

 private:
  struct Timer {
    std::uint64_t id;
    std::chrono::nanoseconds period;
    Clock::time_point next;
    Task task;
  };
  void run();

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Task> queue_;
  std::vector<Timer> timers_;
  std::uint64_t next_id_ = 1;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace sm
