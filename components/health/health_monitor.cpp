#include "health_monitor.hpp"

#include <sstream>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"

namespace sm::health {

void HeartbeatTracker::heard(const std::string& component, const std::string& process, long pid, Clock::time_point now) {
  auto it = entries_.find(component);
  if (it != entries_.end()) {
    Entry& e = it->second;
    const double quiet = std::chrono::duration<double>(now - e.last).count();
    if (e.pid != pid) {
      const long old_pid = e.pid;
      e = Entry{process, pid, now, false};
      pending_.push_back(Change{component, e, quiet, Kind::Restarted, old_pid});
      return;
    }
    if (e.silent) pending_.push_back(Change{component, Entry{process, pid, now, false}, quiet, Kind::Recovered});
  }
  entries_[component] = Entry{process, pid, now, false};
}

std::vector<HeartbeatTracker::Change> HeartbeatTracker::check(Clock::time_point now, std::chrono::duration<double> timeout) {
  std::vector<Change> out;
  out.swap(pending_);
  for (auto& [name, e] : entries_) {
    double age = std::chrono::duration<double>(now - e.last).count();
    if (!e.silent && age > timeout.count()) {
      e.silent = true;
      out.push_back(Change{name, e, age, Kind::Silent});
    }
  }
  return out;
}

const ComponentInfo& HealthMonitor::info() {
  static const ComponentInfo i{
      "health.Monitor",
      "Watches heartbeats; reports a silent component as an event so the launcher restarts its process",
      {
          ParamSpec::Double("timeout_s", 2.5, "s", "silence after which a component is reported").range(1.2, 60),
          ParamSpec::Double("check_period_s", 0.25, "s", "how often silence is checked").range(0.05, 5),
          ParamSpec::String("watch", "", "comma-separated components that must appear (empty: every other component of the deployment)"),
          ParamSpec::Double("startup_grace_s", 10, "s", "time a watched component has to send its first heartbeat").range(0, 600),
      },
      {PortSpec::subscribes<::sm::Heartbeat>(topics::kHeartbeat, bus::QosPreset::Telemetry, "every component's 1 Hz heartbeat")},
      {},
      {{"component_silent", ::sm::Severity::SEVERITY_ERROR, "no heartbeat for timeout_s (the launcher restarts its process per policy)"},
       {"component_recovered", ::sm::Severity::SEVERITY_INFO, "a silent component is heard again"},
       {"component_restarted", ::sm::Severity::SEVERITY_WARNING, "a component is heard with a new pid"},
       {"component_missing", ::sm::Severity::SEVERITY_ERROR,
        "a watched component sent no heartbeat within startup_grace_s, and again each startup_grace_s while it stays unheard (the "
        "launcher restarts its process per policy)"}},
      {{"heartbeats_received", "", ""},
       {"silent_reports", "", ""},
       {"restart_reports", "", ""},
       {"missing_reports", "", "reports of a watched component never heard"},
       {"components_heard", "", "components heard so far", true},
       {"components_silent", "", "components silent now", true}}};
  return i;
}

SM_REGISTER_COMPONENT(HealthMonitor)

HealthMonitor::HealthMonitor(Context ctx) : Component(std::move(ctx), info()) {}

void HealthMonitor::on_configure() {
  std::istringstream in(params().get_string("watch"));
  for (std::string w; std::getline(in, w, ',');) {
    if (!w.empty()) watch_.insert(w);
  }
  if (params().get_string("watch").empty())
    for (const auto& c : deployment_components())
      if (c != name()) watch_.insert(c);
  heartbeats_ = subscribe<::sm::Heartbeat>(topics::kHeartbeat, [this](const ::sm::Heartbeat& hb) {
    if (hb.header().source() == name()) return;
    tracker_.heard(hb.header().source(), hb.process(), hb.pid(), std::chrono::steady_clock::now());
    count("heartbeats_received");
  });
}

void HealthMonitor::on_activate() {
  activated_ = std::chrono::steady_clock::now();
  auto period = std::chrono::duration<double>(params().get_double("check_period_s"));
  timer_ = every(std::chrono::duration_cast<std::chrono::nanoseconds>(period), [this] { check(); });
}

void HealthMonitor::on_deactivate() { cancel_timer(timer_); }

void HealthMonitor::check() {
  auto now = std::chrono::steady_clock::now();
  auto timeout = std::chrono::duration<double>(params().get_double("timeout_s"));
  for (const auto& c : tracker_.check(now, timeout)) {
    char age[32];
    std::snprintf(age, sizeof age, "%.1f", c.silent_for_s);
    const std::string who = "component '" + c.component + "' (process " + c.entry.process + ", pid " + std::to_string(c.entry.pid) + ")";
    switch (c.kind) {
      case HeartbeatTracker::Kind::Silent:
        count("silent_reports");
        emit_event(::sm::Severity::SEVERITY_ERROR, "component_silent", who + " silent for " + age + " s", c.component, c.entry.process,
                   c.entry.pid);
        break;
      case HeartbeatTracker::Kind::Recovered:
        emit_event(::sm::Severity::SEVERITY_INFO, "component_recovered", who + " heard again after " + age + " s", c.component,
                   c.entry.process, c.entry.pid);
        break;
      case HeartbeatTracker::Kind::Restarted:
        count("restart_reports");
        emit_event(::sm::Severity::SEVERITY_WARNING, "component_restarted",
                   who + " restarted: previous instance pid " + std::to_string(c.old_pid) + " went silent " + age +
                       " s before the new one was heard",
                   c.component, c.entry.process, c.entry.pid);
        break;
    }
  }
  double since = std::chrono::duration<double>(now - activated_).count();
  // Never heard after the grace: reported, and again each grace while it stays unheard (the launcher
  // restarts a process that hangs before its first heartbeat; the new instance gets the same grace).
  const double grace = params().get_double("startup_grace_s");
  if (since > grace) {
    for (const auto& w : watch_) {
      if (tracker_.entries().count(w)) continue;
      auto last = missing_reported_.find(w);
      if (last != missing_reported_.end() && std::chrono::duration<double>(now - last->second).count() < grace) continue;
      missing_reported_[w] = now;
      count("missing_reports");
      emit_event(::sm::Severity::SEVERITY_ERROR, "component_missing",
                 "watched component '" + w + "' has sent no heartbeat in " + std::to_string(static_cast<int>(since)) + " s", w);
    }
  }
  std::size_t silent = 0;
  for (const auto& kv : tracker_.entries()) silent += kv.second.silent ? 1 : 0;
  telemetry("components_heard", static_cast<double>(tracker_.entries().size()), "");
  telemetry("components_silent", static_cast<double>(silent), "");
}

}  // namespace sm::health
