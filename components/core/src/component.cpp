#include "spacemind/core/component.hpp"

#include <unistd.h>

#include <future>

#include "spacemind/core/topics.hpp"

namespace sm {

Component::Component(Context context, const ComponentInfo& info)
    : ctx_(std::move(context)), type_(info.type), log_(ctx_.name), started_(std::chrono::steady_clock::now()) {}

Component::~Component() { stop(); }

void Component::start() {
  heartbeat_writer_ = advertise<::sm::Heartbeat>(topics::kHeartbeat, bus::QosPreset::Telemetry);
  event_writer_ = advertise<::sm::Event>(topics::kEvent, bus::QosPreset::Telemetry);
  telemetry_writer_ = advertise<::sm::TelemetryPoint>(topics::kTelemetry, bus::QosPreset::Telemetry);
  command_server_ = std::make_unique<bus::Server<::sm::Command, ::sm::CommandAck>>(
      participant(), topics::kCommandService,
      [this](const ::sm::Command& cmd, std::function<void(::sm::CommandAck)> reply) {
        if (cmd.target() != name() && cmd.target() != "*") return;  // not for us
        post([this, cmd, reply = std::move(reply)] { handle_command(cmd, reply); });
      });
  executor_.start();
  post([this] { publish_heartbeat(); });
  every(std::chrono::seconds(1), [this] { publish_heartbeat(); });
}

void Component::stop() {
  if (stopped_) return;
  stopped_ = true;
  executor_.stop();
  command_server_.reset();
  heartbeat_writer_.reset();
  event_writer_.reset();
  telemetry_writer_.reset();
}

bool Component::run_lifecycle(const char* what, void (Component::*handler)(), ::sm::ComponentState next) {
  auto work = [this, what, handler, next]() -> bool {
    try {
      (this->*handler)();
      state_ = next;
      return true;
    } catch (const std::exception& e) {
      ++errors_;
      log_.error(std::string(what) + " failed: " + e.what());
      emit_event(::sm::Severity::SEVERITY_ERROR, std::string(what) + "_failed", e.what());
      return false;
    }
  };
  if (executor_.running_on_this_thread()) return work();
  auto done = std::make_shared<std::promise<bool>>();
  auto result = done->get_future();
  post([work, done] { done->set_value(work()); });
  return result.get();
}

bool Component::configure() {
  return run_lifecycle("configure", &Component::on_configure, ::sm::ComponentState::STATE_CONFIGURED);
}
bool Component::activate() {
  return run_lifecycle("activate", &Component::on_activate, ::sm::ComponentState::STATE_ACTIVE);
}
void Component::deactivate() {
  if (state_ != ::sm::ComponentState::STATE_ACTIVE) return;
  run_lifecycle("deactivate", &Component::on_deactivate, ::sm::ComponentState::STATE_INACTIVE);
}

std::uint64_t Component::counter(const std::string& name) const {
  if (name == "commands_accepted") return commands_accepted_;
  if (name == "commands_rejected") return commands_rejected_;
  if (name == "events_emitted") return events_emitted_;
  if (name == "errors") return errors_;
  std::lock_guard<std::mutex> l(counters_mu_);
  auto it = counters_.find(name);
  return it == counters_.end() ? 0 : it->second;
}

void Component::count(const std::string& counter, std::uint64_t n) {
  std::lock_guard<std::mutex> l(counters_mu_);
  counters_[counter] += n;
}

void Component::emit_event(::sm::Severity severity, const std::string& id, const std::string& message,
                           const std::string& subject, const std::string& subject_process, long subject_pid) {
  ++events_emitted_;
  if (severity >= ::sm::Severity::SEVERITY_ERROR) ++errors_;
  static const char* kNames[] = {"DEBUG", "INFO", "WARNING", "ERROR", "FATAL"};
  LogLevel level = severity >= ::sm::Severity::SEVERITY_ERROR     ? LogLevel::Error
                   : severity == ::sm::Severity::SEVERITY_WARNING ? LogLevel::Warn
                                                                  : LogLevel::Info;
  log_.write(level, std::string("event ") + kNames[static_cast<int>(severity)] + " " + id + ": " + message);
  if (!event_writer_) return;
  ::sm::Event e;
  e.severity(severity);
  e.id(id);
  e.message(message);
  e.subject(subject);
  e.process(subject_process);
  e.subject_pid(subject_pid);
  event_writer_->write(e);
}

void Component::telemetry(const std::string& point, double value, const std::string& unit) {
  if (!telemetry_writer_) return;
  ::sm::TelemetryPoint t;
  t.name(name() + "." + point);
  t.value(value);
  t.unit(unit);
  telemetry_writer_->write(t);
}

void Component::publish_heartbeat() {
  if (!heartbeat_writer_) return;
  ::sm::Heartbeat hb;
  hb.component_type(type_);
  hb.process(ctx_.process);
  hb.pid(static_cast<int32_t>(::getpid()));
  hb.state(state_.load());
  hb.uptime_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  hb.commands_accepted(commands_accepted_);
  hb.commands_rejected(commands_rejected_);
  hb.events_emitted(events_emitted_);
  hb.errors(errors_);
  {
    std::lock_guard<std::mutex> l(counters_mu_);
    for (const auto& [n, v] : counters_) {
      ::sm::NamedCounter c;
      c.name(n);
      c.value(v);
      hb.counters().push_back(c);
    }
  }
  heartbeat_writer_->write(hb);
}

CommandResult Component::run_builtin(const std::string& cmd, const nlohmann::json& args, bool* known) {
  *known = true;
  if (cmd == "noop") return {true, "noop: " + name() + " alive"};
  if (cmd == "reset_counters") {
    {
      std::lock_guard<std::mutex> l(counters_mu_);
      for (auto& kv : counters_) kv.second = 0;
    }
    commands_accepted_ = 0;
    commands_rejected_ = 0;
    events_emitted_ = 0;
    errors_ = 0;
    return {true, "counters reset"};
  }
  if (cmd == "set_param") {
    if (!args.is_object() || !args.contains("name") || !args["name"].is_string() || !args.contains("value"))
      return {false, "set_param needs {\"name\": \"<param>\", \"value\": <value>}"};
    const std::string pname = args["name"].get<std::string>();
    const auto& v = args["value"];
    const std::string text = v.is_string() ? v.get<std::string>() : v.dump();
    std::optional<ParamValue> old;
    if (ctx_.params.spec(pname)) {
      try {
        old = ctx_.params.value(pname);
      } catch (const std::exception&) {
      }
    }
    std::string err = ctx_.params.set(pname, text);
    if (!err.empty()) return {false, err};
    try {
      on_param_changed(pname);
    } catch (const std::exception& e) {
      if (old) ctx_.params.set(pname, to_text(*old));
      return {false, pname + " rejected by " + name() + ": " + e.what()};
    }
    return {true, pname + " = " + text};
  }
  if (cmd == "shutdown") return {true, name() + " shutting down"};
  *known = false;
  return {};
}

void Component::handle_command(const ::sm::Command& cmd, std::function<void(::sm::CommandAck)> reply) {
  CommandResult result;
  nlohmann::json args = nlohmann::json::object();
  bool parsed = true;
  if (!cmd.args_json().empty()) {
    args = nlohmann::json::parse(cmd.args_json(), nullptr, false);
    parsed = !args.is_discarded();
  }
  if (!parsed) {
    result = {false, "args_json is not valid JSON: " + cmd.args_json().substr(0, 80)};
  } else {
    bool known = false;
    try {
      result = run_builtin(cmd.name(), args, &known);
      if (!known) {
        auto custom = on_command(cmd.name(), args);
        if (custom) result = *custom;
        else result = {false, "unknown command '" + cmd.name() + "' for " + type_ +
                                  " (built-in: noop, reset_counters, set_param, shutdown)"};
      }
    } catch (const std::exception& e) {
      result = {false, cmd.name() + " failed: " + e.what()};
    }
  }
  if (result.accepted) ++commands_accepted_;
  else ++commands_rejected_;
  if (cmd.name() == "reset_counters" && result.accepted) commands_accepted_ = 0;
  ::sm::CommandAck ack;
  ack.responder(name());
  ack.accepted(result.accepted);
  ack.message(result.message);
  reply(ack);
  log_.info("command " + cmd.name() + " from " + cmd.requester() + ": " + (result.accepted ? "accepted" : "rejected") +
            " (" + result.message + ")");
  if (cmd.name() == "shutdown" && result.accepted && shutdown_hook_) shutdown_hook_();
}

}  // namespace sm
