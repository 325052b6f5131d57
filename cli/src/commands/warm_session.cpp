// Warm episodes: see warm_session.hpp.
#include "warm_session.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/inotify.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "deployment.hpp"
#include "launch_status.hpp"
#include "launcher.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/core/types.hpp"
#include "spacemind/record/episode_record.hpp"

namespace sm::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

// The components a warm episode treats apart, by their declared roles (ComponentInfo::roles).
bool resets_scene(const std::string& type) { return Registry::instance().has_role(type, roles::kResetsScene); }
bool starts_episodes(const std::string& type) { return Registry::instance().has_role(type, roles::kStartsEpisodes); }

// A deployment as the running system sees it: each component's params and each service's command,
// with the args substituted. A value that differs between two port assignments depends on a
// service's port, which only a launch knows.
struct Resolved {
  struct Param {
    std::string text;
    bool needs_service = false;
  };
  std::vector<std::pair<std::string, std::string>> components;  // name, type (deployment order)
  std::map<std::string, std::map<std::string, Param>> params;   // component -> param
  std::map<std::string, std::vector<std::string>> services;     // name -> command
  std::set<std::string> scene_services;                         // scene-reset="true"
  std::string fixed;  // everything else a running deployment cannot change: processes, env, transport
};

Resolved resolve(const Deployment& d) {
  std::map<std::string, int> ports_a, ports_b;
  for (const auto& s : d.services) ports_a[s.name] = 1, ports_b[s.name] = 2;
  const auto va = service_vars(d, ports_a, "/bin-a"), vb = service_vars(d, ports_b, "/bin-b");
  auto sub = [](const std::string& t, const std::map<std::string, std::string>& v) {
    std::string unknown;
    auto r = substitute(t, v, &unknown);
    return r ? *r : t;
  };
  Resolved r;
  json fixed = {{"transport", d.transport}, {"env", d.env}};
  for (const auto& p : d.processes) {
    fixed["processes"].push_back(
        {{"name", p.name}, {"env", p.env}, {"restart", p.restart == RestartPolicy::OnFailure}, {"max", p.max_restarts}});
    for (const auto& c : p.components) {
      r.components.emplace_back(c.name, c.type);
      for (const auto& [name, raw] : c.params) {
        const std::string a = sub(raw, va);
        r.params[c.name][name] = {a, a != sub(raw, vb)};
      }
    }
  }
  for (const auto& s : d.services) {
    std::vector<std::string> words;
    for (const auto& w : s.command) words.push_back(sub(w, va));
    r.services[s.name] = words;
    if (s.scene_reset) r.scene_services.insert(s.name);
    fixed["services"].push_back({{"name", s.name}, {"type", s.type}, {"port", s.auto_port ? 0 : s.port}, {"ready", s.ready}});
  }
  r.fixed = fixed.dump();
  return r;
}

// What the next episode sets on a running deployment, or why it cannot.
struct Plan {
  std::string relaunch;                           // non-empty: why the deployment must be relaunched
  std::map<std::string, json> params;             // component -> {param: value}, every one the file sets
  std::optional<std::vector<std::string>> scene;  // the backend's options for its scene reset
};

Plan plan(const Resolved& cur, const Resolved& next) {
  Plan p;
  if (cur.fixed != next.fixed) return p.relaunch = "the processes, services or environment differ", p;
  if (cur.components != next.components) return p.relaunch = "the components differ", p;
  for (const auto& [name, cmd] : next.services) {
    if (next.scene_services.count(name)) {
      if (!p.scene) p.scene = cmd;
      continue;
    }
    if (cur.services.at(name) != cmd) return p.relaunch = "service " + name + "'s command differs", p;
  }
  for (const auto& [name, type] : next.components) {
    const ComponentInfo* info = nullptr;
    if (auto* e = Registry::instance().find(type)) info = &e->info;
    auto spec_of = [&](const std::string& pname) -> const ParamSpec* {
      if (info)
        for (const auto& s : info->params)
          if (s.name == pname) return &s;
      return nullptr;
    };
    const auto& before = cur.params.count(name) ? cur.params.at(name) : std::map<std::string, Resolved::Param>{};
    const auto& after = next.params.count(name) ? next.params.at(name) : std::map<std::string, Resolved::Param>{};
    for (const auto& [pname, v] : before)
      if (!after.count(pname)) return p.relaunch = name + "." + pname + " goes back to its default", p;
    for (const auto& [pname, v] : after) {
      const ParamSpec* spec = spec_of(pname);
      const bool runtime = spec && spec->runtime && !v.needs_service;
      const bool changed = !before.count(pname) || before.at(pname).text != v.text;
      if (changed && !runtime)
        return p.relaunch = name + "." + pname + (v.needs_service ? " depends on a service's port" : " cannot change while running"), p;
      // every runtime value, not only the changed ones: a process the launcher restarted came back
      // with the launch's values, and begin_episode skips what is already set
      if (runtime) p.params[name][pname] = v.text;
    }
  }
  return p;
}

// Waits (inotify on the folder, bounded) until the episode record has at least n steps.
bool wait_for_steps(const fs::path& folder, std::size_t n, double timeout_s) {
  if (n == 0 || record::count_steps(folder) >= n) return true;
  const int fd = ::inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
  if (fd < 0) return false;
  ::inotify_add_watch(fd, folder.c_str(), IN_MODIFY | IN_CLOSE_WRITE | IN_CREATE | IN_MOVED_TO);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  bool ok = false;
  while (!(ok = record::count_steps(folder) >= n)) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) > 0) {
      char buf[4096];
      while (::read(fd, buf, sizeof buf) > 0) {}
    }
  }
  ::close(fd);
  return ok;
}

}  // namespace

struct WarmSession::Impl {
  std::string self_exe, file, log;
  int domain = 0, lease_fd = -1;
  pid_t child = -1;
  std::optional<Resolved> current;
  std::unique_ptr<bus::Participant> participant;
  std::unique_ptr<bus::Client<::sm::Command, ::sm::CommandAck>> commands;
  std::unique_ptr<bus::Reader<::sm::EpisodeResult>> results;
  std::unique_ptr<bus::Reader<::sm::MutationRecord>> mutations;
  int launches = 0;

  std::string launch_log() const { return log + "-" + std::to_string(launches) + ".log"; }
  std::string status_file() const { return log + "-" + std::to_string(launches) + ".status.json"; }
  // Why the deployment stopped, from the launcher's status file; the log to read otherwise.
  std::string why_stopped() const {
    if (auto st = read_launch_status(status_file(), nullptr))
      if (auto text = launch_failure_text(*st)) return *text + " (see " + launch_log() + ")";
    return "see " + launch_log();
  }

  bool alive() {
    if (child <= 0) return false;
    int st = 0;
    if (::waitpid(child, &st, WNOHANG) == child) {
      child = -1;
      return false;
    }
    return true;
  }

  void shutdown() {
    mutations.reset();
    results.reset();
    commands.reset();
    participant.reset();
    current.reset();
    if (child <= 0) return;
    stop_child(child, 30);
    child = -1;
  }

  std::optional<::sm::CommandAck> command(const std::string& target, const std::string& name, const json& args, double timeout_s) {
    ::sm::Command c;
    c.target(target);
    c.name(name);
    c.args_json(args.dump());
    return commands->call(c, bus::Millis(static_cast<long>(timeout_s * 1000)));
  }

  // Launches the deployment with these args; returns "" when every component answers.
  std::string launch(const std::map<std::string, std::string>& args, const Resolved& r, const std::atomic<bool>& stop) {
    shutdown();
    ++launches;  // one log and one status file per launch
    std::vector<std::string> argv = {self_exe, "launch", file, "--domain", std::to_string(domain), "--status", status_file()};
    for (const auto& [k, v] : args) argv.push_back("--arg"), argv.push_back(k + "=" + v);
    SpawnOptions so;
    so.log = launch_log();
    so.own_process_group = true;       // a terminal's Ctrl-C reaches the worker, which stops it
    so.parent_death_signal = SIGTERM;  // a worker killed with -9 takes its deployment with it
    so.keep_fd = lease_fd;             // the domain stays taken while the deployment lives
    child = spawn(argv, so);
    if (child < 0) return std::string("fork: ") + std::strerror(errno);
    participant = std::make_unique<bus::Participant>(bus::ParticipantOptions{domain, "spacemind-warm-session", "", -1});
    commands = std::make_unique<bus::Client<::sm::Command, ::sm::CommandAck>>(*participant, topics::kCommandService);
    results = std::make_unique<bus::Reader<::sm::EpisodeResult>>(*participant, topics::kEpisodeResult, bus::QosPreset::Result);
    mutations = std::make_unique<bus::Reader<::sm::MutationRecord>>(*participant, topics::kMutationRecord, bus::QosPreset::Record);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
    for (const auto& [name, type] : r.components) {
      for (;;) {
        if (stop) return "interrupted";
        if (!alive()) return "the deployment stopped while starting (" + why_stopped() + ")";
        if (std::chrono::steady_clock::now() > deadline) return name + " did not answer within 90 s of the launch (see " + so.log + ")";
        if (auto ack = command(name, "noop", json::object(), 1.0); ack && ack->accepted()) break;
      }
    }
    current = r;
    return "";
  }
};

WarmSession::WarmSession(std::string self_exe, std::string deployment_file, int domain, int lease_fd, std::string log)
    : impl_(std::make_unique<Impl>()) {
  impl_->self_exe = std::move(self_exe);
  impl_->file = std::move(deployment_file);
  impl_->domain = domain;
  impl_->lease_fd = lease_fd;
  impl_->log = std::move(log);
  std::string err;
  if (auto files = resolve_transport("loopback", &err)) {
    ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", files->fastdds_profile.c_str(), 1);
    ::setenv("CYCLONEDDS_URI", files->cyclonedds_uri.c_str(), 1);
  }
}

WarmSession::~WarmSession() { impl_->shutdown(); }
void WarmSession::shutdown() { impl_->shutdown(); }
int WarmSession::launches() const { return impl_->launches; }

EpisodeOutcome WarmSession::run(const EpisodeRequest& req, const std::atomic<bool>& stop) {
  Impl& s = *impl_;
  EpisodeOutcome out;
  out.begun_s = now_s();
  std::map<std::string, std::string> args = req.args;
  args["episode_id"] = req.episode_id;
  args["episode_dir"] = req.folder;
  args["auto_start"] = "false";
  auto loaded = load_deployment(s.file, Registry::instance(), args);
  if (!loaded.ok()) {
    out.kind = EpisodeOutcome::Kind::Refused;
    out.why = loaded.report();
    return out;
  }
  const Resolved next = resolve(*loaded.deployment);
  auto fail = [&](EpisodeOutcome::Kind k, const std::string& why) {
    out.kind = k;
    out.why = why;
    out.ended_s = now_s();
    return out;
  };

  for (int attempt = 0;; ++attempt) {
    Plan p;
    if (!s.alive() || !s.current)
      p.relaunch = "no deployment is up";
    else
      p = plan(*s.current, next);
    if (!p.relaunch.empty()) {
      const double t = now_s();
      const std::string err = s.launch(args, next, stop);
      if (stop) return s.shutdown(), fail(EpisodeOutcome::Kind::Interrupted, "interrupted");
      if (!err.empty()) return s.shutdown(), fail(EpisodeOutcome::Kind::InfraFailure, err);
      out.launched = true;
      out.launch_s = now_s() - t;
      p = plan(*s.current, next);  // the params are the launch's; the scene still gets its reset
    }
    const std::uint64_t not_before = bus::now_ns();
    std::string refused;
    // the scene first (through the gateway), then everyone else, then the agent, which starts
    std::vector<std::pair<std::string, json>> begins;
    std::string scene_by;  // the first gateway
    for (const auto& [name, type] : next.components)
      if (resets_scene(type) && p.scene && scene_by.empty()) scene_by = name, begins.push_back({name, {{"scene", *p.scene}}});
    for (const auto& [name, type] : next.components)
      if (!starts_episodes(type) && name != scene_by) begins.push_back({name, json::object()});
    for (const auto& [name, type] : next.components)
      if (starts_episodes(type)) begins.push_back({name, {{"start", true}}});
    for (auto& [name, a] : begins) {
      a["not_before_ns"] = not_before;
      a["episode_id"] = req.episode_id;
      a["params"] = p.params.count(name) ? p.params[name] : json::object();
      auto ack = s.command(name, "begin_episode", a, 30.0);
      if (!ack) {
        refused = name + " did not acknowledge begin_episode within 30 s";
        break;
      }
      if (!ack->accepted()) {
        refused = name + " refused the episode: " + ack->message();
        break;
      }
    }
    if (refused.empty()) {
      s.current = next;  // what the running deployment now has
      break;
    }
    // a deployment that refuses gets one relaunch; a fresh one that refuses is a failure
    if (out.launched || attempt > 0) return s.shutdown(), fail(EpisodeOutcome::Kind::InfraFailure, refused);
    s.shutdown();
  }

  // the verdict
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(req.timeout_s);
  std::optional<::sm::EpisodeResult> verdict;
  bool aborted = false;
  auto abort_by = deadline;
  while (!verdict) {
    if (auto r = s.results->take_wait(bus::Millis(200))) {
      if (r->episode_id() == req.episode_id) verdict = *r;
      continue;
    }
    if (!s.alive())
      return s.shutdown(), fail(EpisodeOutcome::Kind::InfraFailure, "the deployment stopped during the episode (" + s.why_stopped() + ")");
    const auto now = std::chrono::steady_clock::now();
    if ((stop || now > deadline) && !aborted) {
      for (const auto& [name, type] : next.components)
        if (starts_episodes(type)) s.command(name, "abort_episode", json::object(), 5.0);
      aborted = true;
      abort_by = now + std::chrono::seconds(15);
    }
    if (aborted && now > abort_by) {
      s.shutdown();
      return fail(stop ? EpisodeOutcome::Kind::Interrupted : EpisodeOutcome::Kind::InfraFailure,
                  stop ? "interrupted" : "no verdict within the timeout, nor after the abort");
    }
  }
  if (stop) return fail(EpisodeOutcome::Kind::Interrupted, "interrupted");
  // the runner's bound, not the episode's own limit (max_wall_s): not the model's failure
  if (aborted)
    return fail(EpisodeOutcome::Kind::InfraFailure, "no verdict within " + std::to_string(static_cast<int>(req.timeout_s)) + " s; aborted");
  // summary.json is written before the verdict goes out; memory's steps.jsonl may trail it
  if (const record::SummaryRead sr = record::read_summary(req.folder); !sr.summary)
    return s.shutdown(), fail(EpisodeOutcome::Kind::InfraFailure,
                              sr.present ? "the referee's summary.json in " + req.folder + " cannot be read: " + sr.error
                                         : "the referee's verdict came without summary.json in " + req.folder);
  if (!wait_for_steps(req.folder, verdict->steps(), 5.0))
    return s.shutdown(), fail(EpisodeOutcome::Kind::InfraFailure,
                              "steps.jsonl did not get the episode's " + std::to_string(verdict->steps()) + " records");
  out.kind = EpisodeOutcome::Kind::Finished;
  out.ended_s = now_s();  // the episode's end; the reflection below is not its time
  // self-evolution: the reflection on this episode is in the workspace before the next begins
  if (args.count("learned_workspace") && !args.at("learned_workspace").empty()) {
    const auto by = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (!out.reflected && !stop && std::chrono::steady_clock::now() < by && s.alive())
      if (auto m = s.mutations->take_wait(bus::Millis(200)); m && m->episode_id() == req.episode_id) out.reflected = true;
  }
  return out;
}

}  // namespace sm::cli
