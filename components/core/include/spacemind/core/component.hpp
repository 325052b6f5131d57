// Component base class. A component is a small class constructed from a Context; it declares its
// ports in on_configure() and runs on its own executor thread. It gets for free: a 1 Hz heartbeat
// with counters, events with severity, telemetry counters and points, and the commands noop,
// reset_counters, set_param and shutdown, each answered with a CommandAck.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/core/bus.hpp"
#include "spacemind/core/executor.hpp"
#include "spacemind/core/logger.hpp"
#include "spacemind/core/params.hpp"

namespace sm {

// What the registry knows about a component type without creating one.
struct ComponentInfo {
  std::string type;         // "health.Monitor"
  std::string description;  // one line
  std::vector<ParamSpec> params;
};

struct Context {
  bus::Participant* participant = nullptr;
  std::string name;     // instance name, unique in the deployment
  std::string process;  // deployment process hosting it
  Params params;        // validated values
};

struct CommandResult {
  bool accepted = false;
  std::string message;
};

class Component {
 public:
  Component(Context context, const ComponentInfo& info);
  virtual ~Component();
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;

  // Driven by the host. start() begins the executor, heartbeat and command handling; configure() and
  // activate() run the handlers on the executor and return false (after an error event) if they threw.
  void start();
  bool configure();
  bool activate();
  void deactivate();
  // Stops heartbeats and the executor; call before destruction. Idempotent.
  void stop();

  const std::string& name() const { return ctx_.name; }
  const std::string& type() const { return type_; }
  const std::string& process() const { return ctx_.process; }
  ::sm::ComponentState state() const { return state_.load(); }

  // Set when a shutdown command was accepted; the host watches it.
  void on_shutdown_requested(std::function<void()> fn) { shutdown_hook_ = std::move(fn); }

  // Counters, for tests and telemetry.
  std::uint64_t counter(const std::string& name) const;

 protected:
  virtual void on_configure() {}
  virtual void on_activate() {}
  virtual void on_deactivate() {}
  // Component-specific commands. Return nullopt for an unknown command.
  virtual std::optional<CommandResult> on_command(const std::string& /*name*/, const nlohmann::json& /*args*/) {
    return std::nullopt;
  }
  // After set_param changed a value. Throw to reject; the old value is restored.
  virtual void on_param_changed(const std::string& /*name*/) {}

  bus::Participant& participant() { return *ctx_.participant; }
  const Params& params() const { return ctx_.params; }
  const Logger& log() const { return log_; }

  // Runs fn on this component's executor thread.
  void post(std::function<void()> fn) { executor_.post(std::move(fn)); }
  // Periodic task on the executor thread.
  std::uint64_t every(std::chrono::nanoseconds period, std::function<void()> fn) {
    return executor_.every(period, std::move(fn));
  }
  void cancel_timer(std::uint64_t id) { executor_.cancel(id); }

  // A writer whose samples carry this component's name as header.source.
  template <class T>
  std::unique_ptr<bus::Writer<T>> advertise(const std::string& topic, bus::QosPreset qos) {
    return std::make_unique<bus::Writer<T>>(participant(), topic, qos, name());
  }
  template <class T>
  std::unique_ptr<bus::Writer<T>> advertise(const std::string& topic, const bus::QosSpec& qos) {
    return std::make_unique<bus::Writer<T>>(participant(), topic, qos, name());
  }
  // A reader whose callback runs on this component's executor thread.
  template <class T>
  std::unique_ptr<bus::Reader<T>> subscribe(const std::string& topic, bus::QosPreset qos,
                                            std::function<void(const T&)> on_sample) {
    auto shared = std::make_shared<std::function<void(const T&)>>(std::move(on_sample));
    return std::make_unique<bus::Reader<T>>(participant(), topic, qos, [this, shared, topic](const T& s) {
      auto copy = std::make_shared<T>(s);
      post([this, shared, copy, topic] {
        try {
          (*shared)(*copy);
        } catch (const std::exception& e) {  // a bad sample must not take the process down
          emit_event(::sm::Severity::SEVERITY_ERROR, "handler_failed", "sample on " + topic + ": " + e.what());
        }
      });
    });
  }

  void emit_event(::sm::Severity severity, const std::string& id, const std::string& message,
                  const std::string& subject = "", const std::string& subject_process = "", long subject_pid = 0);
  void count(const std::string& counter, std::uint64_t n = 1);
  void telemetry(const std::string& point, double value, const std::string& unit);

 private:
  void publish_heartbeat();
  void handle_command(const ::sm::Command& cmd, std::function<void(::sm::CommandAck)> reply);
  CommandResult run_builtin(const std::string& name, const nlohmann::json& args, bool* known);
  bool run_lifecycle(const char* what, void (Component::*handler)(), ::sm::ComponentState next);

  Context ctx_;
  std::string type_;
  Logger log_;
  Executor executor_;
  std::atomic<::sm::ComponentState> state_{::sm::ComponentState::STATE_UNCONFIGURED};
  std::chrono::steady_clock::time_point started_;
  std::function<void()> shutdown_hook_;

  mutable std::mutex counters_mu_;
  std::map<std::string, std::uint64_t> counters_;
  std::atomic<std::uint64_t> commands_accepted_{0}, commands_rejected_{0}, events_emitted_{0}, errors_{0};

  std::unique_ptr<bus::Writer<::sm::Heartbeat>> heartbeat_writer_;
  std::unique_ptr<bus::Writer<::sm::Event>> event_writer_;
  std::unique_ptr<bus::Writer<::sm::TelemetryPoint>> telemetry_writer_;
  std::unique_ptr<bus::Server<::sm::Command, ::sm::CommandAck>> command_server_;
  bool stopped_ = false;
};

}  // namespace sm
