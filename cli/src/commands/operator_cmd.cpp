// spacemind operator: the operator in the loop, from a terminal. It joins the deployment's domain,
// sees the motions control holds for approval (sm/control/approval) and the e-stop's state
// (sm/control/stop), and sends control's and the referee's operator commands with acks:
//
//   spacemind operator pending                         the motions waiting now
//   spacemind operator approve [--id N]                the waiting motion (or motion N)
//   spacemind operator deny --reason TEXT [--id N]     the model reads the reason
//   spacemind operator estop [--reason TEXT]           latched stop; prints its latency
//   spacemind operator reset                           releases the e-stop
//   spacemind operator verdict --success | --failure REASON [--distance M] [--score S] [--notes T] [--episode ID]
//   spacemind operator script FILE                     a scripted operator (rehearsals, CI; see below)
//
// A script is JSON: {"operator": "...", "motions": [{"decide": "approve"|"deny", "reason": "...",
// "estop_after_s": S, "reset_after_s": S}, ...], "default": "approve"|"deny"|"none", "verdict":
// {"success": ..., "failure": ..., "distance_m": ..., "notes": ...}}. Motion i (in the order they
// come) gets motions[i], later ones the default (with --keep-going, counted afresh in each episode); estop_after_s engages the e-stop that
// long after approving (mid-motion), reset_after_s releases it that long after. The verdict is entered when the referee asks for one (its
// awaiting_operator_verdict event); with --measure-from-truth the scripted operator "measures" the distance as a person with a tape measure
// would, from the emulator's pose truth on the bus (a rehearsal only: a real lab's bridge publishes none, and it then says it could not
// measure), and judges success by --band MIN,MAX. It stops after the verdict or --duration S.
#include "operator_cmd.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/exit_codes.hpp"

namespace sm::cli {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_operator_stop = 0;

double ms_between(std::uint64_t a_ns, std::uint64_t b_ns) { return (static_cast<double>(b_ns) - static_cast<double>(a_ns)) / 1e6; }

// One operator on the bus: the approval and stop topics, the command client, and the events.
class Operator {
 public:
  Operator(int domain, std::string who, bool measure)
      : who_(std::move(who)),
        participant_({domain, "spacemind operator (" + who_ + ")", ""}),  // the requester of every command it sends
        client_(participant_, topics::kCommandService),
        approvals_(participant_, topics::kMotionApproval, bus::QosPreset::Record,
                   [this](const ::sm::MotionApproval& m) { on_approval(m); }),
        stops_(participant_, topics::kMotionStop, bus::QosPreset::State, [this](const ::sm::MotionStop& m) { on_stop(m); }),
        events_(participant_, topics::kEvent, bus::QosPreset::Telemetry, [this](const ::sm::Event& e) { on_event(e); }),
        telemetry_(participant_, topics::kTelemetry, bus::QosPreset::Telemetry, [this](const ::sm::TelemetryPoint& t) { on_point(t); }),
        heartbeats_(participant_, topics::kHeartbeat, bus::QosPreset::Telemetry, [this](const ::sm::Heartbeat& h) {
          std::lock_guard<std::mutex> lock(mu_);
          types_[h.header().source()] = h.component_type();
          cv_.notify_all();
        }) {
    if (measure)  // the rehearsal's tape measure: the emulator's truth (a lab bridge publishes none)
      truth_ = std::make_unique<bus::Reader<::sm::PoseTruth>>(participant_, topics::kPoseTruth, bus::QosPreset::State,
                                                              [this](const ::sm::PoseTruth& t) {
                                                                std::lock_guard<std::mutex> lock(mu_);
                                                                if (std::isfinite(t.surface_distance_m()))
                                                                  measured_ = t.surface_distance_m();
                                                              });
  }
  std::optional<double> measured() {
    std::lock_guard<std::mutex> lock(mu_);
    return measured_;
  }

  // The component that holds a role (ComponentInfo::roles: commands_motion, judges), as the
  // deployment's heartbeats name it; waits up to a few heartbeats. Empty (and says so) when none.
  std::string find(const char* role, double timeout_s = 5) {
    std::unique_lock<std::mutex> lock(mu_);
    std::string name;
    cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
      for (const auto& [n, type] : types_)
        if (Registry::instance().has_role(type, role)) return name = n, true;
      return false;
    });
    if (name.empty()) std::fprintf(stderr, "spacemind operator: no component with the role %s answers on this domain\n", role);
    return name;
  }

  // Sends to the component that holds a role; nullopt when none does or no ack came in time.
  std::optional<::sm::CommandAck> command_role(const char* role, const std::string& name, const json& args, double timeout_s = 10) {
    const std::string target = find(role);
    if (target.empty()) return std::nullopt;
    return command(target, name, args, timeout_s);
  }

  // Sends one command; prints and returns the ack (nullopt: none in time).
  std::optional<::sm::CommandAck> command(const std::string& target, const std::string& name, const json& args, double timeout_s = 10) {
    const auto timeout = bus::Millis(static_cast<long>(timeout_s * 1000));
    if (!client_.wait_for_service(timeout)) {
      std::fprintf(stderr, "spacemind operator: no component answers commands on this domain\n");
      return std::nullopt;
    }
    ::sm::Command c;
    c.target(target);
    c.name(name);
    c.args_json(args.dump());
    auto ack = client_.call(c, timeout);
    if (!ack)
      std::fprintf(stderr, "spacemind operator: no acknowledgement from %s within %.0f s\n", target.c_str(), timeout_s);
    else
      std::printf("%s %s: %s\n", ack->responder().c_str(), ack->accepted() ? "ACCEPTED" : "REJECTED", ack->message().c_str());
    std::fflush(stdout);
    return ack;
  }

  // The motions whose latest state is pending (waits up to `settle` for the history).
  std::vector<::sm::MotionApproval> pending(Clock::duration settle) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, settle, [&] { return !motions_.empty(); });
    std::vector<::sm::MotionApproval> out;
    for (const auto& [id, m] : motions_)
      if (m.state() == "pending") out.push_back(m);
    return out;
  }

  // Engages the e-stop and prints how long each hop took on this host's clock.
  bool estop(const std::string& reason) {
    std::uint32_t engagements_before;
    {
      std::lock_guard<std::mutex> lock(mu_);
      engagements_before = engagements_;
      forward_ms_.reset();
    }
    const std::uint64_t asked = bus::now_ns();
    auto ack = command_role(roles::kCommandsMotion, "estop", {{"reason", reason.empty() ? "operator e-stop" : reason}});
    if (!ack || !ack->accepted()) return false;
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, std::chrono::seconds(3), [&] { return engagements_ > engagements_before && forward_ms_; });
    if (engagements_ > engagements_before)
      std::printf("e-stop latency: control engaged it %.1f ms after the request", ms_between(asked, stop_stamp_ns_));
    else
      std::printf("e-stop: control's MotionStop not seen within 3 s");
    if (forward_ms_)
      std::printf("; the gateway published topic.stop %.1f ms after that (%.1f ms in all)\n", *forward_ms_,
                  ms_between(asked, stop_stamp_ns_) + *forward_ms_);
    else
      std::printf("; no gateway reported forwarding it within 3 s\n");
    std::fflush(stdout);
    return true;
  }

  // Blocks until a motion is pending that is not in `seen`, or the deadline / a stop.
  std::optional<::sm::MotionApproval> next_pending(std::set<std::uint64_t>& seen, Clock::time_point deadline) {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      for (const auto& [id, m] : motions_)
        if (m.state() == "pending" && !seen.count(id)) {
          seen.insert(id);
          return m;
        }
      if (g_operator_stop || Clock::now() >= deadline || verdict_asked_) return std::nullopt;
      cv_.wait_for(lock, std::chrono::milliseconds(100));
    }
  }
  bool verdict_asked() {
    std::lock_guard<std::mutex> lock(mu_);
    return verdict_asked_;
  }
  // The episode that asked for a verdict; forgets the request (the next episode asks again).
  std::string next_verdict() {
    std::lock_guard<std::mutex> lock(mu_);
    verdict_asked_ = false;
    judged_ = verdict_episode_;
    return std::exchange(verdict_episode_, std::string());
  }

 private:
  void on_approval(const ::sm::MotionApproval& m) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      motions_[m.command_id()] = m;
    }
    cv_.notify_all();
  }
  void on_stop(const ::sm::MotionStop& m) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (m.engaged() && m.engagements() > engagements_) stop_stamp_ns_ = m.header().stamp_ns();
      engagements_ = std::max(engagements_, m.engagements());
    }
    cv_.notify_all();
  }
  void on_event(const ::sm::Event& e) {
    if (e.id() != "awaiting_operator_verdict") return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      const std::string episode = e.message().substr(0, e.message().find(' '));
      if (episode == judged_) return;  // the referee's reminder, sent before it had our verdict
      verdict_asked_ = true;
      verdict_episode_ = episode;
    }
    cv_.notify_all();
  }
  void on_point(const ::sm::TelemetryPoint& t) {
    const std::string n = t.name();  // "<gateway>.stop_forward_ms"
    if (n.size() < 16 || n.compare(n.size() - 16, 16, ".stop_forward_ms") != 0) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      forward_ms_ = t.value();
    }
    cv_.notify_all();
  }

  std::string who_;
  bus::Participant participant_;
  bus::Client<::sm::Command, ::sm::CommandAck> client_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::uint64_t, ::sm::MotionApproval> motions_;
  std::uint32_t engagements_ = 0;
  std::uint64_t stop_stamp_ns_ = 0;
  std::optional<double> forward_ms_;
  bool verdict_asked_ = false;
  std::string verdict_episode_, judged_;  // the episode asking for a verdict; the last one given one
  bus::Reader<::sm::MotionApproval> approvals_;
  bus::Reader<::sm::MotionStop> stops_;
  bus::Reader<::sm::Event> events_;
  bus::Reader<::sm::TelemetryPoint> telemetry_;
  std::map<std::string, std::string> types_;  // component -> type, from the heartbeats
  bus::Reader<::sm::Heartbeat> heartbeats_;
  std::unique_ptr<bus::Reader<::sm::PoseTruth>> truth_;
  std::optional<double> measured_;
};

int run_script(Operator& op, const std::string& file, const Parsed& o) {
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "spacemind operator: cannot open the script %s\n", file.c_str());
    return 2;
  }
  json s = json::parse(in, nullptr, false);
  if (s.is_discarded() || !s.is_object()) {
    std::fprintf(stderr, "spacemind operator: %s is not a JSON object\n", file.c_str());
    return 2;
  }
  const json motions = s.value("motions", json::array());
  const std::string fallback = s.value("default", "approve");
  if (fallback != "approve" && fallback != "deny" && fallback != "none") {
    std::fprintf(stderr, "spacemind operator: %s: default must be approve, deny or none\n", file.c_str());
    return 2;
  }
  const double duration = o.number("duration", 600);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(duration));
  const bool keep_going = o.has("keep-going");  // a campaign's: one operator for episode after episode
  std::set<std::uint64_t> seen;
  std::signal(SIGINT, [](int) { g_operator_stop = 1; });
  std::signal(SIGTERM, [](int) { g_operator_stop = 1; });
  int verdicts = 0, failures = 0;
  do {
    // one episode: its motions in the order they come get the script's rules, then its verdict
    std::size_t n = 0;
    std::deque<std::pair<Clock::time_point, std::string>> timers;  // pending estop / reset actions
    while (!g_operator_stop && Clock::now() < deadline && !op.verdict_asked()) {
      // timed actions first (an e-stop mid-motion)
      while (!timers.empty() && Clock::now() >= timers.front().first) {
        const std::string what = timers.front().second;
        timers.pop_front();
        if (what == "estop")
          op.estop("scripted operator e-stop (mid-motion)");
        else
          op.command_role(roles::kCommandsMotion, "reset_estop", json::object());
      }
      const auto wake =
          timers.empty() ? std::min(deadline, Clock::now() + std::chrono::milliseconds(200)) : std::min(deadline, timers.front().first);
      auto m = op.next_pending(seen, wake);
      if (!m) continue;
      const json rule = n < motions.size() ? motions[n] : json{{"decide", fallback}};
      ++n;
      const std::string decide = rule.value("decide", fallback);
      std::printf("motion %llu pending: %s -> %s\n", static_cast<unsigned long long>(m->command_id()), m->summary().c_str(),
                  decide.c_str());
      if (decide == "approve") {
        op.command_role(roles::kCommandsMotion, "approve_motion", {{"command_id", m->command_id()}});
        if (rule.contains("estop_after_s")) {
          const auto at = Clock::now() +
                          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(rule["estop_after_s"].get<double>()));
          timers.emplace_back(at, "estop");
          if (rule.contains("reset_after_s"))
            timers.emplace_back(
                at + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(rule["reset_after_s"].get<double>())),
                "reset");
        }
      } else if (decide == "deny") {
        op.command_role(roles::kCommandsMotion, "deny_motion",
                        {{"command_id", m->command_id()}, {"reason", rule.value("reason", "denied by the scripted operator")}});
      }
    }
    for (const auto& t : timers)  // a reset still owed: never leave the robot latched by a script
      if (t.second == "reset") op.command_role(roles::kCommandsMotion, "reset_estop", json::object());
    if (!op.verdict_asked()) {
      if (!keep_going || !g_operator_stop)
        std::fprintf(stderr, "spacemind operator: the referee did not ask for a verdict within %.0f s\n", duration);
      break;
    }
    json v = s.value("verdict", json::object());
    if (o.has("measure-from-truth")) {
      auto d = op.measured();
      double lo = 0.5, hi = 1.5;
      std::sscanf(o.get("band", "0.5,1.5").c_str(), "%lf,%lf", &lo, &hi);
      if (!d) {
        v = {{"success", false}, {"failure", "not_measured"}, {"notes", "the scripted operator could not read the emulator's distance"}};
      } else {
        const bool ok = *d >= lo && *d <= hi;
        v["success"] = ok;
        v["distance_m"] = std::round(*d * 100) / 100;
        if (!ok) v["failure"] = *d < lo ? "too_close" : "out_of_band";
        v["notes"] = v.value("notes", std::string("")) + (v.value("notes", std::string("")).empty() ? "" : "; ") +
                     "scripted operator: distance read from the emulator's truth, success band " + o.get("band", "0.5,1.5") + " m";
      }
    }
    if (!v.contains("success")) {
      std::fprintf(stderr, "spacemind operator: the script gives no verdict (\"verdict\": {\"success\": ...}) and nothing was measured\n");
      return 1;
    }
    const std::string episode = op.next_verdict();  // the episode asking; the next one starts afresh
    if (!episode.empty()) v["episode_id"] = episode;
    auto ack = op.command_role(roles::kJudges, "operator_verdict", v);
    ++verdicts;
    if (!ack || !ack->accepted()) ++failures;
  } while (keep_going && !g_operator_stop && Clock::now() < deadline);
  if (keep_going) return failures ? 1 : 0;  // stopped by its campaign
  return verdicts == 1 && failures == 0 ? 0 : 1;
}

}  // namespace

int cmd_operator(const std::vector<std::string>& positional, const Parsed& o) {
  if (positional.empty()) return usage_error("operator", "say what to do");
  const std::string action = positional[0];
  const int domain = static_cast<int>(o.has("domain") ? o.integer("domain") : env_integer("SPACEMIND_DOMAIN_ID", 0, 232, 0));
  const char* user = std::getenv("USER");
  std::string who = o.get("name", user ? user : "operator");
  if (action == "script" && !o.has("name") && positional.size() == 2) {  // the script names its operator
    std::ifstream in(positional[1]);
    json s = in ? json::parse(in, nullptr, false) : json();
    if (s.is_object() && s.contains("operator") && s["operator"].is_string()) who = s["operator"].get<std::string>();
  }
  Operator op(domain, who, o.has("measure-from-truth"));
  auto id_or_pending = [&]() -> std::optional<std::uint64_t> {
    if (o.has("id")) return static_cast<std::uint64_t>(o.integer("id"));
    auto p = op.pending(std::chrono::seconds(2));
    if (p.empty()) {
      std::fprintf(stderr, "spacemind operator: no motion is waiting for approval\n");
      return std::nullopt;
    }
    return p.back().command_id();
  };
  if (action == "pending") {
    auto p = op.pending(std::chrono::seconds(2));
    if (p.empty()) std::printf("no motion is waiting for approval\n");
    for (const auto& m : p)
      std::printf("motion %llu: %s (waits up to %.0f s)\n", static_cast<unsigned long long>(m.command_id()), m.summary().c_str(),
                  m.timeout_s());
    return 0;
  }
  if (action == "approve" || action == "deny") {
    auto id = id_or_pending();
    if (!id) return 1;
    json args = {{"command_id", *id}};
    if (action == "deny") {
      if (o.get("reason").empty()) {
        std::fprintf(stderr, "spacemind operator deny: --reason TEXT is required (the model reads it)\n");
        return sm::exit_code::kUsage;
      }
      args["reason"] = o.get("reason");
    }
    auto ack = op.command_role(roles::kCommandsMotion, action == "approve" ? "approve_motion" : "deny_motion", args);
    return ack && ack->accepted() ? 0 : 1;
  }
  if (action == "estop") return op.estop(o.get("reason")) ? 0 : 1;
  if (action == "reset") {
    auto ack = op.command_role(roles::kCommandsMotion, "reset_estop", json::object());
    return ack && ack->accepted() ? 0 : 1;
  }
  if (action == "verdict") {
    if (o.has("success") == o.has("failure")) {
      std::fprintf(stderr, "spacemind operator verdict: give --success or --failure REASON\n");
      return sm::exit_code::kUsage;
    }
    json v = {{"success", o.has("success")}};
    if (o.has("failure")) v["failure"] = o.get("failure");
    if (o.has("distance")) v["distance_m"] = o.number("distance");
    if (o.has("score")) v["score"] = o.number("score");
    if (o.has("notes")) v["notes"] = o.get("notes");
    if (o.has("episode")) v["episode_id"] = o.get("episode");
    auto ack = op.command_role(roles::kJudges, "operator_verdict", v);
    return ack && ack->accepted() ? 0 : 1;
  }
  if (action == "script") {
    if (positional.size() != 2) return usage_error("operator", "script needs its FILE");
    return run_script(op, positional[1], o);
  }
  std::fprintf(stderr, "spacemind operator: unknown action '%s' (pending, approve, deny, estop, reset, verdict, script)\n", action.c_str());
  return sm::exit_code::kUsage;
}

}  // namespace sm::cli
