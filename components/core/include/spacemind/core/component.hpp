// Component base class. A component is a small class constructed from a Context; it declares its
// ports in on_configure() and runs on its own executor thread. It gets for free: a 1 Hz heartbeat
// with counters, events with severity, telemetry counters and points, and the commands noop,
// reset_counters, set_param, begin_episode and shutdown, each answered with a CommandAck.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/core/bus.hpp"
#include "spacemind/core/executor.hpp"
#include "spacemind/core/logger.hpp"
#include "spacemind/params/params.hpp"

namespace sm {

// A port: a topic a component publishes or subscribes to, or a request/reply service it serves or
// calls. Declared once in ComponentInfo; advertise(), subscribe(), serve() and client() take the
// QoS from the declaration and refuse a port that is not declared, so the generated documentation
// (`spacemind components --markdown TYPE`) is the code's own account of its wiring.
enum class PortKind { Publishes, Subscribes, Serves, Calls };
const char* to_string(PortKind kind);

struct PortSpec {
  PortKind kind = PortKind::Publishes;
  std::string topic;  // a service's base name for Serves/Calls; "{name}" stands for the instance name
  std::string type;   // "sm::Image"; a service: "sm::ToolRequest -> sm::ToolReply"
  bus::QosSpec qos;   // topics only (services use bus::request_qos / reply_qos)
  std::string qos_name;
  std::string description;

  template <class T>
  static PortSpec publishes(std::string topic, bus::QosPreset qos, std::string description) {
    return {PortKind::Publishes, std::move(topic),    bus::detail::type_ops<T>().type_name,
            bus::qos_spec(qos),  bus::to_string(qos), std::move(description)};
  }
  template <class T>
  static PortSpec publishes(std::string topic, const bus::QosSpec& qos, std::string description) {
    return {PortKind::Publishes, std::move(topic), bus::detail::type_ops<T>().type_name, qos, bus::describe(qos), std::move(description)};
  }
  template <class T>
  static PortSpec subscribes(std::string topic, bus::QosPreset qos, std::string description) {
    return {PortKind::Subscribes, std::move(topic),    bus::detail::type_ops<T>().type_name,
            bus::qos_spec(qos),   bus::to_string(qos), std::move(description)};
  }
  template <class T>
  static PortSpec subscribes(std::string topic, const bus::QosSpec& qos, std::string description) {
    return {PortKind::Subscribes, std::move(topic), bus::detail::type_ops<T>().type_name, qos, bus::describe(qos), std::move(description)};
  }
  template <class Req, class Rep>
  static PortSpec serves(std::string service, std::string description) {
    return {PortKind::Serves, std::move(service), service_type<Req, Rep>(), {}, "request/reply", std::move(description)};
  }
  template <class Req, class Rep>
  static PortSpec calls(std::string service, std::string description) {
    return {PortKind::Calls, std::move(service), service_type<Req, Rep>(), {}, "request/reply", std::move(description)};
  }

 private:
  template <class Req, class Rep>
  static std::string service_type() {
    return std::string(bus::detail::type_ops<Req>().type_name) + " -> " + bus::detail::type_ops<Rep>().type_name;
  }
};

// A component-specific command (the built-in noop, reset_counters, set_param and shutdown are every
// component's).
struct CommandSpec {
  std::string name;
  std::string arguments;  // JSON shape, e.g. "{}" or "{\"reason\": string}"
  std::string description;
};

// An event id the component may emit, with its usual severity.
struct EventSpec {
  std::string id;
  ::sm::Severity severity = ::sm::Severity::SEVERITY_INFO;
  std::string description;
};

// A counter in the heartbeat, or a telemetry point.
struct TelemetrySpec {
  std::string name;
  std::string unit;  // "" for counters
  std::string description;
  bool point = false;  // true: a TelemetryPoint (published as <instance>.<name>), false: a heartbeat counter
};

// What the registry knows about a component type without creating one.
// What a component is to the programs that drive a deployment (run, the warm session, the
// operator, the console): they find components by role, never by instance name or type.
namespace roles {
inline constexpr const char* kStartsEpisodes =
    "starts_episodes";  // begin_episode {"start": true} / start_episode / abort_episode fly the episode
inline constexpr const char* kResetsScene = "resets_scene";  // begin_episode {"scene": [...]} resets the backend's scene (warm episodes)
inline constexpr const char* kBackendBridge = "backend_bridge";    // brings the backend's sensors onto the bus (an episode needs it)
inline constexpr const char* kJudges = "judges";                   // the verdict; operator_verdict goes to it
inline constexpr const char* kHoldsMemory = "holds_memory";        // the episode's memory (an episode needs it)
inline constexpr const char* kServesTools = "serves_tools";        // the tool endpoint the agent calls (an episode needs it)
inline constexpr const char* kCommandsMotion = "commands_motion";  // motion approval and the e-stop (approve_motion, estop, ...)
}  // namespace roles

struct ComponentInfo {
  std::string type;         // "health.Monitor"
  std::string description;  // one line
  std::vector<ParamSpec> params;
  std::vector<PortSpec> ports;
  std::vector<CommandSpec> commands;
  std::vector<EventSpec> events;
  std::vector<TelemetrySpec> telemetry;
  std::vector<std::string> roles;  // roles:: names

  const PortSpec* port(PortKind kind, const std::string& topic, const std::string& instance) const;
  bool declares_event(const std::string& id) const;
  bool declares_command(const std::string& name) const;
  bool has_role(const std::string& role) const;
};

struct Context {
  bus::Participant* participant = nullptr;
  std::string name;                                // instance name, unique in the deployment
  std::string process;                             // deployment process hosting it
  Params params;                                   // validated values
  std::vector<std::string> deployment_components;  // every component of the deployment (empty when hosted alone)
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
  virtual std::optional<CommandResult> on_command(const std::string& /*name*/, const nlohmann::json& /*args*/) { return std::nullopt; }
  // Inside on_command: who sent the command (the Command's requester, e.g. "sm-ground console
  // (console 127.0.0.1)" or "spacemind operator (alice)").
  const std::string& command_requester() const { return command_requester_; }
  // After set_param changed a value. Throw to reject; the old value is restored.
  virtual void on_param_changed(const std::string& /*name*/) {}
  // A new episode on a deployment that stays up (warm episodes). The built-in begin_episode
  // command {"params": {NAME: VALUE, ...}, "not_before_ns": N, ...} has set the episode's params (all
  // or none; a fixed param refuses the command) and calls this on the executor: drop what belongs
  // to the previous episode. A sample stamped before not_before_ns belongs to it. Throw to refuse;
  // the old params are restored.
  virtual void on_begin_episode(const nlohmann::json& /*args*/, std::uint64_t /*not_before_ns*/) {}

  bus::Participant& participant() { return *ctx_.participant; }
  const Params& params() const { return ctx_.params; }
  const Logger& log() const { return log_; }

  // Runs fn on this component's executor thread.
  void post(std::function<void()> fn) { executor_.post(std::move(fn)); }
  // Periodic task on the executor thread.
  std::uint64_t every(std::chrono::nanoseconds period, std::function<void()> fn) { return executor_.every(period, std::move(fn)); }
  void cancel_timer(std::uint64_t id) { executor_.cancel(id); }

  // Ports, as declared in ComponentInfo (std::logic_error for one that is not): a writer whose
  // samples carry this component's name as header.source; a reader whose callback runs on this
  // component's executor thread (a bad sample becomes an event, never a crash) or, with
  // subscribe_direct, on the middleware thread without a copy (for MiB frames a component hands to
  // another thread itself); a request/reply server and client.
  template <class T>
  std::unique_ptr<bus::Writer<T>> advertise(const std::string& topic) {
    const PortSpec& p = declared(PortKind::Publishes, topic, bus::detail::type_ops<T>().type_name);
    return std::make_unique<bus::Writer<T>>(participant(), topic, p.qos, name());
  }
  template <class T>
  std::unique_ptr<bus::Reader<T>> subscribe(const std::string& topic, std::function<void(const T&)> on_sample) {
    const PortSpec& p = declared(PortKind::Subscribes, topic, bus::detail::type_ops<T>().type_name);
    auto shared = std::make_shared<std::function<void(const T&)>>(std::move(on_sample));
    return std::make_unique<bus::Reader<T>>(participant(), topic, p.qos, [this, shared, topic](const T& s) {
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
  template <class T>
  std::unique_ptr<bus::Reader<T>> subscribe_direct(const std::string& topic, std::function<void(const T&)> on_sample) {
    const PortSpec& p = declared(PortKind::Subscribes, topic, bus::detail::type_ops<T>().type_name);
    return std::make_unique<bus::Reader<T>>(participant(), topic, p.qos, [gate = direct_gate_, cb = std::move(on_sample)](const T& s) {
      DirectGate::Pass pass(*gate);
      if (pass) cb(s);
    });
  }
  template <class Req, class Rep>
  std::unique_ptr<bus::Server<Req, Rep>> serve(const std::string& service, typename bus::Server<Req, Rep>::Handler handler) {
    declared(PortKind::Serves, service, PortSpec::serves<Req, Rep>("", "").type);
    return std::make_unique<bus::Server<Req, Rep>>(participant(), service, std::move(handler));
  }
  template <class Req, class Rep>
  std::unique_ptr<bus::Client<Req, Rep>> client(const std::string& service) {
    declared(PortKind::Calls, service, PortSpec::calls<Req, Rep>("", "").type);
    return std::make_unique<bus::Client<Req, Rep>>(participant(), service);
  }
  // Every component of the deployment this one runs in (from the container).
  const std::vector<std::string>& deployment_components() const { return ctx_.deployment_components; }

  void emit_event(::sm::Severity severity, const std::string& id, const std::string& message, const std::string& subject = "",
                  const std::string& subject_process = "", long subject_pid = 0);
  void count(const std::string& counter, std::uint64_t n = 1);
  void telemetry(const std::string& point, double value, const std::string& unit);

 private:
  const PortSpec& declared(PortKind kind, const std::string& topic, const std::string& type) const;
  static bool builtin_event(const std::string& id);
  std::string command_list() const;
  void publish_heartbeat();
  void handle_command(const ::sm::Command& cmd, std::function<void(::sm::CommandAck)> reply);
  CommandResult run_builtin(const std::string& name, const nlohmann::json& args, bool* known);
  CommandResult begin_episode(const nlohmann::json& args);
  // set_param and begin_episode: sets {NAME: VALUE} all or none, calls on_param_changed for each
  // changed one, then `then`; a throw restores every old value. "" or why not.
  std::string set_params(const nlohmann::json& values, const std::function<void()>& then, std::vector<std::string>* changed);
  bool run_lifecycle(const char* what, void (Component::*handler)(), ::sm::ComponentState next);

  Context ctx_;
  const ComponentInfo& info_;
  std::string type_;
  std::string command_requester_;  // executor thread: the requester of the command being handled
  Logger log_;
  Executor executor_;
  std::atomic<::sm::ComponentState> state_{::sm::ComponentState::STATE_UNCONFIGURED};
  std::chrono::steady_clock::time_point started_;
  std::function<void()> shutdown_hook_;

  mutable std::mutex counters_mu_;
  std::map<std::string, std::uint64_t> counters_;
  std::set<std::string> undeclared_events_;
  std::atomic<std::uint64_t> commands_accepted_{0}, commands_rejected_{0}, events_emitted_{0}, errors_{0};

  std::unique_ptr<bus::Writer<::sm::Heartbeat>> heartbeat_writer_;
  std::unique_ptr<bus::Writer<::sm::Event>> event_writer_;
  std::unique_ptr<bus::Writer<::sm::TelemetryPoint>> telemetry_writer_;
  std::unique_ptr<bus::Server<::sm::Command, ::sm::CommandAck>> command_server_;
  bool stopped_ = false;
  // subscribe_direct's callbacks run on the middleware thread and touch the derived component's
  // state. stop() closes the gate and waits for the ones running, so after it returns none runs and
  // the component can be destroyed, whatever order its members are declared in. Shared: a reader that
  // outlives the component still finds the gate closed. (A direct callback must not call stop().)
  struct DirectGate {
    std::mutex mu;
    std::condition_variable cv;
    int running = 0;
    bool closed = false;
    void close() {
      std::unique_lock<std::mutex> l(mu);
      closed = true;
      cv.wait(l, [this] { return running == 0; });
    }
    class Pass {  // one callback's passage: open while the gate was open when it arrived
     public:
      explicit Pass(DirectGate& g) : g_(g) {
        std::lock_guard<std::mutex> l(g_.mu);
        open_ = !g_.closed;
        if (open_) ++g_.running;
      }
      ~Pass() {
        if (!open_) return;
        std::lock_guard<std::mutex> l(g_.mu);
        if (--g_.running == 0) g_.cv.notify_all();
      }
      explicit operator bool() const { return open_; }
      Pass(const Pass&) = delete;
      Pass& operator=(const Pass&) = delete;

     private:
      DirectGate& g_;
      bool open_ = false;
    };
  };
  std::shared_ptr<DirectGate> direct_gate_ = std::make_shared<DirectGate>();
};

}  // namespace sm
