// health.Monitor: watches every component's heartbeat and reports silence as an event.
#pragma once

#include <chrono>
#include <map>
#include <set>
#include <string>

#include "spacemind/core/component.hpp"

namespace sm::health {

// Pure bookkeeping, testable without DDS: who was heard when, and who has gone silent.
class HeartbeatTracker {
 public:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    std::string process;
    long pid = 0;
    Clock::time_point last;
    bool silent = false;
  };
  enum class Kind { Silent, Recovered, Restarted };
  struct Change {
    std::string component;
    Entry entry;          // the component as now known (new pid after a restart)
    double silent_for_s;  // how long it had been quiet
    Kind kind;
    long old_pid = 0;  // Restarted: the pid of the instance that is gone
  };

  void heard(const std::string& component, const std::string& process, long pid, Clock::time_point now);
  // Components that crossed the timeout (went silent), came back, or came back with a new pid
  // (their process was restarted) since the last call.
  std::vector<Change> check(Clock::time_point now, std::chrono::duration<double> timeout);
  const std::map<std::string, Entry>& entries() const { return entries_; }

 private:
  std::map<std::string, Entry> entries_;
  std::vector<Change> pending_;
};

class HealthMonitor : public Component {
 public:
  explicit HealthMonitor(Context ctx);
  static const ComponentInfo& info();

 protected:
  void on_configure() override;
  void on_activate() override;
  void on_deactivate() override;

 private:
  void check();

  HeartbeatTracker tracker_;
  std::set<std::string> watch_;
  std::map<std::string, std::chrono::steady_clock::time_point> missing_reported_;  // never heard: when last reported
  std::chrono::steady_clock::time_point activated_;
  std::unique_ptr<bus::Reader<::sm::Heartbeat>> heartbeats_;
  std::uint64_t timer_ = 0;
};

}  // namespace sm::health
