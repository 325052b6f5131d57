#include "spacemind/core/component.hpp"

#include <unistd.h>
#include <algorithm>

#include <future>

#include "spacemind/core/topics.hpp"

namespace sm {

const char* to_string(PortKind kind) {
  switch (kind) {
    case PortKind::Publishes: return "publishes";
    case PortKind::Subscribes: return "subscribes";
    case PortKind::Serves: return "serves";
    case PortKind::Calls: return "calls";
  }
  return "?";
}

namespace {
// A declared topic matches: "{name}" is the instance's name, any other "{...}" one path segment.
bool topic_matches(const std::string& pattern, const std::string& topic, const std::string& instance) {
  std::size_t p = 0, t = 0;
  while (p < pattern.size()) {
    if (pattern[p] == '{') {
      const std::size_t close = pattern.find('}', p);
      if (close == std::string::npos) return pattern.compare(p, std::string::npos, topic, t, std::string::npos) == 0;
      const std::string var = pattern.substr(p + 1, close - p - 1);
      p = close + 1;
      if (var == "name") {
        if (topic.compare(t, instance.size(), instance) != 0) return false;
        t += instance.size();
      } else {
        const std::size_t end = topic.find('/', t);
        const std::size_t next = end == std::string::npos ? topic.size() : end;
        if (next == t) return false;
        t = next;
      }
      continue;
    }
    if (t >= topic.size() || topic[t] != pattern[p]) return false;
    ++p, ++t;
  }
  return t == topic.size();
}
}  // namespace

const PortSpec* ComponentInfo::port(PortKind kind, const std::string& topic, const std::string& instance) const {
  for (const auto& p : ports)
    if (p.kind == kind && topic_matches(p.topic, topic, instance)) return &p;
  return nullptr;
}
bool ComponentInfo::declares_event(const std::string& id) const {
  for (const auto& e : events)
    if (e.id == id) return true;
  return false;
}
bool ComponentInfo::declares_command(const std::string& n) const {
  for (const auto& c : commands)
    if (c.name == n) return true;
  return false;
}

bool ComponentInfo::has_role(const std::string& role) const { return std::find(roles.begin(), roles.end(), role) != roles.end(); }

Component::Component(Context context, const ComponentInfo& info)
    : ctx_(std::move(context)), info_(info), type_(info.type), log_(ctx_.name), started_(std::chrono::steady_clock::now()) {}

const PortSpec& Component::declared(PortKind kind, const std::string& topic, const std::string& type) const {
  const PortSpec* p = info_.port(kind, topic, name());
  if (!p || p->type != type)
    throw std::logic_error(type_ + " " + to_string(kind) + " " + type + " on '" + topic +
                           "' but its ComponentInfo does not declare that port (add it to ports)");
  return *p;
}

Component::~Component() { stop(); }

void Component::start() {
  // housekeeping: every component's ports (components/core/README.md), not declared per type
  heartbeat_writer_ = std::make_unique<bus::Writer<::sm::Heartbeat>>(participant(), topics::kHeartbeat, bus::QosPreset::Telemetry, name());
  event_writer_ = std::make_unique<bus::Writer<::sm::Event>>(participant(), topics::kEvent, bus::QosPreset::Telemetry, name());
  telemetry_writer_ =
      std::make_unique<bus::Writer<::sm::TelemetryPoint>>(participant(), topics::kTelemetry, bus::QosPreset::Telemetry, name());
  command_server_ = std::make_unique<bus::Server<::sm::Command, ::sm::CommandAck>>(
      participant(), topics::kCommandService, [this](const ::sm::Command& cmd, std::function<void(::sm::CommandAck)> reply) {
        if (cmd.target() != name() && cmd.target() != "*") return;  // not for us
        post([this, cmd, reply = std::move(reply)] { handle_command(cmd, reply); });
      });
  executor_.on_error([this](const std::string& what) {
    log_.error("a task failed: " + what);
    emit_event(::sm::Severity::SEVERITY_ERROR, "handler_failed", what);
  });
  executor_.start();
  post([this] { publish_heartbeat(); });
  every(std::chrono::seconds(1), [this] { publish_heartbeat(); });
}

void Component::stop() {
  if (stopped_) return;
  stopped_ = true;
  direct_gate_->close();  // no middleware-thread callback runs after this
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
      log_.error(std::string(what) + " failed: " + e.what());  // the ERROR event below counts it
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

bool Component::configure() { return run_lifecycle("configure", &Component::on_configure, ::sm::ComponentState::STATE_CONFIGURED); }
bool Component::activate() { return run_lifecycle("activate", &Component::on_activate, ::sm::ComponentState::STATE_ACTIVE); }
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

void Component::emit_event(::sm::Severity severity, const std::string& id, const std::string& message, const std::string& subject,
                           const std::string& subject_process, long subject_pid) {
  ++events_emitted_;
  if (severity >= ::sm::Severity::SEVERITY_ERROR) ++errors_;
  if (!info_.declares_event(id) && !builtin_event(id)) {
    std::lock_guard<std::mutex> l(counters_mu_);
    if (undeclared_events_.insert(id).second)
      log_.error("event '" + id + "' is not declared in " + type_ + "'s ComponentInfo (its documentation misses it)");
  }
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
    if (const std::string err = set_params({{pname, text}}, nullptr, nullptr); !err.empty()) return {false, err};
    return {true, pname + " = " + text};
  }
  if (cmd == "begin_episode") return begin_episode(args);
  if (cmd == "shutdown") return {true, name() + " shutting down"};
  *known = false;
  return {};
}

std::string Component::set_params(const nlohmann::json& values, const std::function<void()>& then, std::vector<std::string>* changed_out) {
  std::vector<std::pair<std::string, std::string>> old;  // what to restore, in the order set
  auto restore = [&] {
    for (auto it = old.rbegin(); it != old.rend(); ++it) ctx_.params.set(it->first, it->second);
  };
  std::vector<std::string> changed;
  for (auto it = values.begin(); it != values.end(); ++it) {
    const std::string pname = it.key();
    const std::string text = it.value().is_string() ? it.value().get<std::string>() : it.value().dump();
    const ParamSpec* spec = ctx_.params.spec(pname);
    const std::string before = spec ? to_text(ctx_.params.value(pname)) : "";
    std::string perr;
    const auto parsed = spec ? parse_param(*spec, text, &perr) : std::nullopt;
    if (parsed && to_text(*parsed) == before) continue;  // the same value ("3.0" is 3)
    if (const std::string err = ctx_.params.set(pname, text); !err.empty()) {
      restore();
      return err;
    }
    old.emplace_back(pname, before);
    changed.push_back(pname);
  }
  std::string rejected_by;
  try {
    for (const auto& n : changed) rejected_by = n, on_param_changed(n);
    rejected_by.clear();
    if (then) then();
  } catch (const std::exception& e) {
    restore();
    for (const auto& n : changed) {
      try {
        on_param_changed(n);  // back to the old values
      } catch (const std::exception&) {}
    }
    return (rejected_by.empty() ? "refused by " : rejected_by + " rejected by ") + name() + ": " + e.what();
  }
  if (changed_out) *changed_out = changed;
  return "";
}

CommandResult Component::begin_episode(const nlohmann::json& args) {
  if (!args.is_object() || (args.contains("params") && !args["params"].is_object()) ||
      (args.contains("not_before_ns") && !args["not_before_ns"].is_number_unsigned()))
    return {false, "begin_episode needs {\"params\": {NAME: VALUE, ...}, \"not_before_ns\": N}"};
  const std::uint64_t not_before = args.value("not_before_ns", std::uint64_t{0});
  std::vector<std::string> changed;
  const std::string err = set_params(
      args.value("params", nlohmann::json::object()), [&] { on_begin_episode(args, not_before); }, &changed);
  if (!err.empty()) return {false, "begin_episode: " + err};
  std::string list;
  for (const auto& n : changed) list += (list.empty() ? "" : ", ") + n;
  return {true, "episode begun" + (list.empty() ? std::string() : " (" + list + " changed)")};
}

namespace {
const char* state_label(::sm::ComponentState s) {
  switch (s) {
    case ::sm::ComponentState::STATE_UNCONFIGURED: return "unconfigured";
    case ::sm::ComponentState::STATE_CONFIGURED: return "configured";
    case ::sm::ComponentState::STATE_ACTIVE: return "active";
    case ::sm::ComponentState::STATE_INACTIVE: return "inactive";
    case ::sm::ComponentState::STATE_FINALIZED: return "finalized";
  }
  return "unknown";
}
}  // namespace

void Component::handle_command(const ::sm::Command& cmd, std::function<void(::sm::CommandAck)> reply) {
  CommandResult result;
  nlohmann::json args = nlohmann::json::object();
  bool parsed = true;
  if (!cmd.args_json().empty()) {
    args = nlohmann::json::parse(cmd.args_json(), nullptr, false);
    parsed = !args.is_discarded();
  }
  // Commands are served from start(), before configure: what works on the component's own state
  // (an episode, its ports) waits until it is active. The housekeeping ones answer at any time.
  const bool housekeeping = cmd.name() == "noop" || cmd.name() == "reset_counters" || cmd.name() == "set_param" || cmd.name() == "shutdown";
  const ::sm::ComponentState now = state_.load();
  if (!parsed) {
    result = {false, "args_json is not valid JSON: " + cmd.args_json().substr(0, 80)};
  } else if (!housekeeping && now != ::sm::ComponentState::STATE_ACTIVE) {
    result = {false, cmd.name() + " refused: " + name() + " is not active yet (" + state_label(now) + "); send it again once it is"};
  } else {
    bool known = false;
    try {
      result = run_builtin(cmd.name(), args, &known);
      if (!known && !info_.declares_command(cmd.name())) {
        result = {false, "unknown command '" + cmd.name() + "' for " + type_ + " (" + command_list() + ")"};
      } else if (!known) {
        command_requester_ = cmd.requester();
        auto custom = on_command(cmd.name(), args);
        if (custom)
          result = *custom;
        else
          result = {false, "unknown command '" + cmd.name() + "' for " + type_ + " (" + command_list() + ")"};
      }
    } catch (const std::exception& e) { result = {false, cmd.name() + " failed: " + e.what()}; }
  }
  if (result.accepted)
    ++commands_accepted_;
  else
    ++commands_rejected_;
  if (cmd.name() == "reset_counters" && result.accepted) commands_accepted_ = 0;
  ::sm::CommandAck ack;
  ack.responder(name());
  ack.accepted(result.accepted);
  ack.message(result.message);
  reply(ack);
  log_.info("command " + cmd.name() + " from " + cmd.requester() + ": " + (result.accepted ? "accepted" : "rejected") + " (" +
            result.message + ")");
  if (cmd.name() == "shutdown" && result.accepted && shutdown_hook_) shutdown_hook_();
}

bool Component::builtin_event(const std::string& id) {
  // the lifecycle's own events (run_lifecycle) and a failed sample handler (subscribe)
  return id == "configure_failed" || id == "activate_failed" || id == "deactivate_failed" || id == "handler_failed";
}

std::string Component::command_list() const {
  std::string s = "built-in: noop, reset_counters, set_param, begin_episode, shutdown";
  for (const auto& c : info_.commands) s += ", " + c.name;
  return s;
}

}  // namespace sm
