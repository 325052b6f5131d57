// A component's own thread: runs posted tasks and periodic timers one at a time, in order. A task
// that throws is reported through the error handler and the thread carries on.
// WorkerPool: a few threads and a bounded queue, for work that may block (a tool call that waits
// for the world, a script): one slow task holds one worker, not the others.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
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
  // Called (on the executor's thread) with what a task threw; default: a line on stderr.
  void on_error(std::function<void(const std::string&)> handler);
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
  void guarded(const Task& t);

  std::function<void(const std::string&)> on_error_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Task> queue_;
  std::vector<Timer> timers_;
  std::uint64_t next_id_ = 1;
  bool stopping_ = false;
  std::thread thread_;
};

class WorkerPool {
 public:
  using Task = std::function<void()>;
  // threads workers; at most max_queued tasks waiting beyond those running.
  WorkerPool(unsigned threads, std::size_t max_queued);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // false (and the task is not run) when the queue is full or the pool stopped: the caller answers
  // "busy" instead of queueing without bound.
  bool post(Task task);
  // Lets the running tasks finish, drops the queued ones, joins.
  void stop();
  void on_error(std::function<void(const std::string&)> handler);

 private:
  void run();
  std::function<void(const std::string&)> on_error_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Task> queue_;
  std::size_t max_queued_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace sm
