// `spacemind run [--task T] [--satellite S] [--mode M] [--condition C] ...`
// Launches deployment/episode.xml (redis-server, simulator, stand-in model, gateway, components,
// referee) as a child `spacemind launch`, follows the episode as a ground observer (Cyclone DDS,
// ground/src/episode_follower.hpp), prints
// one line per step and the referee's outcome, then stops the deployment cleanly. The launcher's
// own log goes to <episode folder>/launch.log, its machine-readable status (why the deployment
// ended, each process's exits and restarts) to launch-status.json, which is what run reads.
#include "run_cmd.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "console_link.hpp"
#include "deployment.hpp"
#include "launch_status.hpp"
#include "launcher.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/campaign/campaign.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/domain/domain_lease.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/ground/episode_follower.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/safe_name.hpp"

namespace sm::cli {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_interrupted{false};

std::string fixed(double v, int dp) {
  if (!std::isfinite(v)) return "n/a";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", dp, v);
  return b;
}

}  // namespace

std::map<std::string, std::string> model_args(const Parsed& o, bool say) {
  std::map<std::string, std::string> out;
  if (o.has("model")) {
    // with an endpoint of one's own, a name that is no alias is the model that endpoint serves
    const std::string m = o.get("model", "");
    std::vector<std::string> aliases;
    {
      std::ifstream in(paths::config_file("models.json"));
      auto j = nlohmann::json::parse(in, nullptr, false);
      if (!j.is_discarded() && j.contains("models") && j["models"].is_object())
        for (auto it = j["models"].begin(); it != j["models"].end(); ++it) aliases.push_back(it.key());
    }
    if (o.has("vlm-url") && std::find(aliases.begin(), aliases.end(), m) == aliases.end() && !o.has("model-id")) {
      if (say)
        std::printf("  model %s is not an alias in config/models.json: sent as the served model id (entry openai-compatible)\n", m.c_str());
      out["model"] = "openai-compatible";
      out["model_id"] = m;
    } else {
      out["model"] = m;
    }
  }
  if (o.has("vlm-url")) out["vlm_url"] = o.get("vlm-url", "");
  if (o.has("model-id")) out["model_id"] = o.get("model-id", "");
  return out;
}

namespace {

// The components an episode of this deployment needs up before it starts, and the one that starts
// it: found by their roles (ComponentInfo::roles), not by instance name.
struct EpisodeComponents {
  std::vector<std::string> needed;
  std::string starter;
};
EpisodeComponents episode_components(const std::string& file) {
  EpisodeComponents out;
  auto loaded = load_deployment(file, Registry::instance());
  if (!loaded.ok()) return out;
  const auto& reg = Registry::instance();
  for (const auto& p : loaded.deployment->processes)
    for (const auto& c : p.components) {
      bool needed = false;
      for (const char* role : {roles::kStartsEpisodes, roles::kBackendBridge, roles::kJudges, roles::kHoldsMemory, roles::kServesTools})
        needed = needed || reg.has_role(c.type, role);
      if (needed) out.needed.push_back(c.name);
      if (out.starter.empty() && reg.has_role(c.type, roles::kStartsEpisodes)) out.starter = c.name;
    }
  return out;
}

struct EndedWithoutVerdict {
  std::string failure;  // process_failed, service_failed, deployment_stopped, interrupted, no_verdict
  std::string detail;
};

// The launcher's own account of a failure that ended the deployment (a service that died, a
// required process that failed for good, one that did not start), from its status file
// (launch_status.hpp); none when it did not end by a failure.
std::optional<EndedWithoutVerdict> launcher_failure(const fs::path& out) {
  auto status = read_launch_status(record::EpisodeFolder{out}.launch_status().string(), nullptr);
  if (!status || !status->ended_by) return std::nullopt;
  auto text = launch_failure_text(*status);
  if (!text) return std::nullopt;
  const std::string& kind = status->ended_by->kind;
  return EndedWithoutVerdict{kind == "service_failed" || kind == "process_failed" ? kind : "deployment_stopped", *text};
}

EndedWithoutVerdict ended_without_verdict(const fs::path& out, bool launcher_exited, bool interrupted, double timeout_s) {
  if (interrupted) return {"interrupted", "spacemind run was interrupted before the verdict"};
  if (!launcher_exited)
    return {"no_verdict", "no verdict within " + fixed(timeout_s, 0) + " s (spacemind run's bound); the deployment was stopped"};
  if (auto f = launcher_failure(out)) return *f;
  return {"deployment_stopped", "the deployment stopped before the episode ended (see launch.log)"};
}

// summary.json from spacemind run itself (temp + fsync + rename), unless the referee wrote one.
// With replace_aborted, a summary.json the referee wrote for an episode the shutdown aborted is
// replaced (and kept inside, as referee_verdict): the cause is the failure, not the abort.
void write_launcher_summary(const fs::path& out, const EndedWithoutVerdict& named, const std::string& episode_id, const std::string& task,
                            const std::string& satellite, const std::string& mode, const std::string& condition,
                            bool replace_aborted = false) {
  const record::SummaryRead referee = record::read_summary(out);
  if (referee.summary && !(replace_aborted && referee.summary->failure == "aborted")) return;
  record::Summary s{episode_id,
                    task,
                    satellite,
                    mode,
                    condition,
                    false,
                    named.failure,
                    named.detail,
                    static_cast<unsigned>(record::count_steps(out)),
                    std::string(record::verdict_source::kLauncher)};
  if (referee.summary)
    s.fields["referee_verdict"] = record::to_json(*referee.summary);
  else if (referee.present)
    s.fields["unreadable_summary"] = referee.error;  // kept as a fact, replaced by the named outcome
  std::string err;
  if (!record::write_summary(out, s, &err)) std::fprintf(stderr, "spacemind run: cannot write summary.json: %s\n", err.c_str());
}

}  // namespace

namespace {

// What one run is: the deployment, the episode's identity and folder, its domain and bounds, and the
// launcher's command line (only what the user set: the deployment owns the defaults).
struct RunPlan {
  std::string deployment, task, satellite, mode, condition, episode_id;
  fs::path out;
  std::optional<domain::DomainLease> lease;
  int domain = 0;
  double timeout_s = 0;
  bool evolving = false;  // self-evolution on: the reflection follows the verdict
  std::vector<std::string> argv;
};

// Refuses what can be refused before anything starts (exit code), else fills the plan.
std::optional<int> plan_run(const Parsed& o, const std::string& self_exe, RunPlan& p) {
  // The deployment owns the defaults: run passes on only what the user set, and reads the rest
  // (for its own lines and the episode's name) from the file's <arg> defaults.
  p.deployment = o.get("deployment", paths::deployment_dir() + "/episode.xml");
  std::map<std::string, std::string> defaults;
  {
    auto loaded = load_deployment(p.deployment, Registry::instance());
    if (!loaded.ok()) {
      std::fputs(loaded.report().c_str(), stderr);
      std::fprintf(stderr, "spacemind run: %s is not a deployment it can launch; nothing was started\n", p.deployment.c_str());
      return sm::exit_code::kInvalid;
    }
    for (const auto& a : loaded.deployment->args) defaults[a.name] = a.value;
  }
  auto value = [&](const char* option, const char* arg) { return o.has(option) ? o.get(option, "") : defaults[arg]; };
  p.task = value("task", "task"), p.satellite = value("satellite", "satellite");
  p.mode = value("mode", "mode"), p.condition = value("condition", "condition");
  const auto known = campaign::Known::shipped();
  bool ok = true;
  for (const auto& [arg, v] : {std::pair{"task", p.task}, {"satellite", p.satellite}, {"mode", p.mode}, {"condition", p.condition}})
    if (const std::string why = known.problem(arg, v); !why.empty()) {
      std::fprintf(stderr, "spacemind run: %s\n", why.c_str());
      ok = false;
    }
  if (!ok) return sm::exit_code::kUsage;
  char stamp[32];
  std::time_t now = std::time(nullptr);
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::gmtime(&now));
  p.episode_id = o.get("episode-id", p.task + "-" + p.satellite + "-" + p.mode + "-" + p.condition + "-" + stamp);
  // the id names the episode's folder (runs/<id>/) and every record of it: one safe path component
  if (const std::string why = paths::name_problem("episode id", p.episode_id); !why.empty()) {
    std::fprintf(stderr, "spacemind run: %s\n", why.c_str());
    return sm::exit_code::kUsage;
  }
  p.out = fs::absolute(o.get("out", "runs/" + p.episode_id));
  std::error_code ec;
  if (fs::exists(p.out, ec) && !fs::is_empty(p.out, ec)) {
    std::fprintf(stderr, "spacemind run: %s exists and is not empty; an episode folder holds one episode (choose another --out)\n",
                 p.out.c_str());
    return sm::exit_code::kFailed;
  }
  fs::create_directories(p.out, ec);
  if (ec) {
    std::fprintf(stderr, "spacemind run: cannot create %s: %s\n", p.out.c_str(), ec.message().c_str());
    return sm::exit_code::kFailed;
  }
  // a domain of its own: the machine-wide allocator's lease, inherited by the deployment it launches
  // (no two episodes on one machine share a domain, whoever started them)
  if (!o.has("domain")) {
    p.lease = domain::DomainLease::acquire();
    if (!p.lease) {
      std::fprintf(stderr, "spacemind run: no free DDS domain id (20-229 are all held); give --domain\n");
      return sm::exit_code::kFailed;
    }
  }
  p.domain = p.lease ? p.lease->domain() : static_cast<int>(o.integer("domain", 0));
  // the follower's own bound: past the episode's wall-clock limit, with time for the verdict
  // the verdict's longest wait: --timeout, else the episode's own wall-clock limit and two minutes
  p.timeout_s = o.has("timeout") ? o.number("timeout") : number_or(value("max-wall-s", "max_wall_s"), 1800) + 120;
  p.argv = {self_exe,
            "launch",
            p.deployment,
            "--domain",
            std::to_string(p.domain),
            "--status",
            record::EpisodeFolder{p.out}.launch_status().string()};
  auto arg = [&](const std::string& name, const std::string& v) {
    p.argv.push_back("--arg");
    p.argv.push_back(name + "=" + v);
  };
  for (const char* name : {"task", "satellite", "mode", "condition"})
    if (o.has(name)) arg(name, o.get(name, ""));
  arg("episode_id", p.episode_id);
  arg("episode_dir", p.out.string());
  if (o.has("stress")) arg("stress", o.get("stress", "none"));
  if (o.has("anomaly")) arg("anomaly", o.get("anomaly", "none"));
  if (o.has("tool-profile")) arg("tool_profile", o.get("tool-profile", ""));
  for (const auto& [k, v] : model_args(o, true)) arg(k, v);
  if (o.has("max-steps")) arg("max_steps", o.get("max-steps", "50"));
  if (o.has("max-wall-s")) arg("max_wall_s", o.get("max-wall-s", "1800"));
  if (o.has("delta-v-budget")) arg("delta_v_budget", o.get("delta-v-budget", "0"));
  if (o.has("console")) arg("auto_start", "false");  // started through the console once it sees the deployment
  auto sets = o.options.equal_range("set");          // any other deployment argument: --set NAME=VALUE
  for (auto it = sets.first; it != sets.second; ++it) {
    p.argv.push_back("--arg");
    p.argv.push_back(it->second);
    if (it->second.rfind("learned_workspace=", 0) == 0 && it->second.size() > 18) p.evolving = true;
  }
  return std::nullopt;
}

// The episode as a ground observer sees it: the skills line first, then each step once, in order,
// however the samples arrive (a late discovery delivers the history at once), and the reflection.
struct Watch {
  bool started = false;
  unsigned next = 1;
  std::map<unsigned, std::string> pending;
  std::set<unsigned> seen;
  bool mutation_seen = false;
  std::string mutation_line;
  std::unique_ptr<ground::EpisodeFollower> follower;

  void flush(bool all = false) {  // in step order; with all, also after a gap
    for (auto it = pending.begin(); it != pending.end() && (all || it->first <= next);) {
      if (it->first >= next) std::fputs(it->second.c_str(), stdout), next = it->first + 1;
      it = pending.erase(it);
    }
    std::fflush(stdout);
  }
  void on_start(const std::string& summary_json) {
    if (started) return;
    auto j = nlohmann::json::parse(summary_json, nullptr, false);
    if (j.is_discarded() || !j.contains("route")) return;
    std::string helpers;
    for (const auto& h : j["route"].value("helper_skills", nlohmann::json::array())) helpers += " " + h.get<std::string>();
    std::printf("  skills: %s +%s (%s%s) | tool profile %s | model %s\n", j["route"].value("task_skill", "").c_str(), helpers.c_str(),
                j["route"].value("fallback_used", false) ? "fallback: " : "", j["route"].value("reason", "").c_str(),
                j.value("tool_profile", "").c_str(),
                (j.value("model", "") + (j.value("model_id", "").empty() ? "" : " (" + j.value("model_id", "") + ")")).c_str());
    started = true;
    flush();
  }
  void on_step(const ground::FollowedStep& r) {
    std::string line = "step " + std::to_string(r.step) + "  " + (r.tool.empty() ? std::string("(no action)") : r.tool) + " " +
                       (r.tool.empty() ? "" : r.arguments_json);
    if (line.size() > 150) line = line.substr(0, 147) + "...";
    char buf[400];
    std::snprintf(buf, sizeof buf, "  %-72s range %s m%s\n", line.c_str(), fixed(r.range_m, 2).c_str(),
                  r.tool_ok || r.tool.empty() ? "" : "  [refused/failed]");
    pending.emplace(r.step, buf);
    seen.insert(r.step);
    if (started) flush();
  }
  void on_mutation(const ground::FollowedMutation& m) {
    if (mutation_seen) return;
    mutation_seen = true;
    mutation_line = "  learned: " + m.action + (m.skill.empty() ? "" : " " + m.skill + " v" + std::to_string(m.version)) + " - " +
                    (m.applied                 ? "applied"
                     : m.action == "no_change" ? "nothing to learn"
                                               : "rejected by the gate") +
                    " (" + m.gate_result + (m.reason.empty() ? "" : ": " + m.reason.substr(0, 160)) + ")\n";
  }
  // false (and says why) when the follower cannot start
  bool follow(int domain, const std::string& episode_id) {
    try {
      ground::EpisodeFollower::Callbacks cb;
      cb.on_start = [this](const std::string& j) { on_start(j); };
      cb.on_step = [this](const ground::FollowedStep& r) { on_step(r); };
      cb.on_mutation = [this](const ground::FollowedMutation& m) { on_mutation(m); };
      follower = std::make_unique<ground::EpisodeFollower>(domain, episode_id, cb);
      return true;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "spacemind run: the ground follower cannot start: %s\n", e.what());
      return false;
    }
  }
};

struct Ending {
  std::optional<ground::FollowedVerdict> verdict;
  bool launcher_exited = false;
};

// Follows the episode until its verdict (with the records and, when evolving, the reflection that
// trail it), the launcher's exit, an interrupt or the bound; the deployment is then stopped.
Ending wait_for_verdict(const RunPlan& p, Watch& w, pid_t child) {
  Ending e;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(p.timeout_s);
  int launcher_status = 0;
  while (!g_interrupted && std::chrono::steady_clock::now() < deadline) {
    e.verdict = w.follower->poll(std::chrono::milliseconds(200));
    if (e.verdict) {
      // The verdict can overtake the records on a cold start (the follower discovered the referee
      // before the agent): the deployment still holds them (transient local), so take them before
      // stopping it, within a bound.
      const auto records_by = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while ((!w.started || w.seen.size() < e.verdict->steps) && std::chrono::steady_clock::now() < records_by && !g_interrupted)
        w.follower->poll(std::chrono::milliseconds(100));
      const auto reflected_by = std::chrono::steady_clock::now() + std::chrono::seconds(120);
      while (p.evolving && !w.mutation_seen && std::chrono::steady_clock::now() < reflected_by && !g_interrupted)
        w.follower->poll(std::chrono::milliseconds(100));
      break;
    }
    if (::waitpid(child, &launcher_status, WNOHANG) == child) {
      e.launcher_exited = true;
      e.verdict = w.follower->poll(std::chrono::milliseconds(0));  // a verdict that came with the exit
      break;
    }
  }
  // launcher_exited stays "it stopped by itself": a timeout's message must not say otherwise
  if (!e.launcher_exited) stop_child(child, 30);
  w.flush(true);
  return e;
}

// The outcome, printed, with the episode's summary.json made whole: the launcher's failure when it
// ended the episode, a named outcome when no verdict came, the referee's verdict otherwise.
int report_outcome(const RunPlan& p, const Watch& w, const Ending& e) {
  const fs::path& out = p.out;
  // An abort that the launcher's stop caused (a service died, a required process failed for good)
  // is that failure's outcome, not the agent's abort.
  std::optional<EndedWithoutVerdict> stopped_by_failure;
  if (e.verdict && !e.verdict->success && e.verdict->failure == "aborted") stopped_by_failure = launcher_failure(out);
  if (stopped_by_failure) {
    write_launcher_summary(out, *stopped_by_failure, p.episode_id, p.task, p.satellite, p.mode, p.condition, true);
    std::printf("\nOUTCOME: FAILURE - %s (the episode was aborted when the launcher stopped the deployment)\n  %s\n",
                stopped_by_failure->failure.c_str(), stopped_by_failure->detail.c_str());
    std::printf("  See %s\n", record::EpisodeFolder{out}.launch_log().c_str());
    return sm::exit_code::kFailed;
  }
  if (!e.verdict) {
    const char* why = g_interrupted ? "interrupted" : e.launcher_exited ? "the deployment stopped before the episode ended" : "timed out";
    // No verdict: the episode folder still gets a summary.json, with a named outcome (why the
    // deployment ended) instead of the referee's verdict, so that nothing is left unexplained.
    const EndedWithoutVerdict named = ended_without_verdict(out, e.launcher_exited, g_interrupted, p.timeout_s);
    write_launcher_summary(out, named, p.episode_id, p.task, p.satellite, p.mode, p.condition);
    std::printf("\nOUTCOME: FAILURE - %s (no verdict: %s)\n  %s\n", named.failure.c_str(), why, named.detail.c_str());
    std::printf("  See %s\n", record::EpisodeFolder{out}.launch_log().c_str());
    std::ifstream log(record::EpisodeFolder{out}.launch_log());
    int shown = 0;
    for (std::string line; std::getline(log, line) && shown < 5;)
      if (line.find(" E ") != std::string::npos || line.rfind("E ", 0) == 0) std::printf("  %s\n", line.c_str()), ++shown;
    return sm::exit_code::kFailed;
  }
  const auto& r = *e.verdict;
  // The verdict came over the bus; its summary.json must be in the folder too. When the referee
  // could not write it (a full disk, say), try once more from the verdict and say plainly why not.
  bool summary_missing = false;
  if (!record::read_summary(out).summary) {
    record::Summary s{p.episode_id, p.task,    p.satellite, p.mode,  p.condition,
                      r.success,    r.failure, r.detail,    r.steps, std::string(record::verdict_source::kRefereeFromBus)};
    std::string err;
    summary_missing = !record::write_summary(out, s, &err);
    std::fprintf(stderr, "spacemind run: ERROR: the referee could not write %s%s%s\n", record::EpisodeFolder{out}.summary().c_str(),
                 summary_missing ? ", nor could spacemind run: " : "; spacemind run wrote it from the verdict", err.c_str());
  }
  std::printf("\nOUTCOME: %s%s%s\n", r.success ? "SUCCESS" : "FAILURE", r.success ? "" : " - ", r.failure.c_str());
  std::printf("  %s\n", r.detail.c_str());
  std::printf("  steps %u | final surface distance %s m | delta-v %s %s", r.steps, fixed(r.final_surface_distance_m, 2).c_str(),
              fixed(r.delta_v_used, 2).c_str(), r.delta_v_unit.c_str());
  if (std::isfinite(r.inspection_score)) std::printf(" | inspection score %s / 100", fixed(r.inspection_score, 1).c_str());
  std::printf("\n");
  if (p.evolving)
    std::fputs(w.mutation_line.empty() ? "  learned: no reflection arrived within 120 s of the verdict\n" : w.mutation_line.c_str(),
               stdout);
  std::printf("  episode folder: %s (summary.json, steps.jsonl, trace/, frames/, sim-truth.jsonl, launch.log, launch-status.json)\n",
              out.c_str());
  if (summary_missing) return sm::exit_code::kFailed;  // the verdict is known, but the episode's record is not whole
  return r.success ? sm::exit_code::kOk : sm::exit_code::kEpisodeFailed;
}

}  // namespace

int cmd_run(const Parsed& o, const std::string& self_exe) {
  RunPlan p;
  if (auto refused = plan_run(o, self_exe, p)) return *refused;
  // the observer joins the same loopback domain
  std::string err;
  auto files = resolve_transport("loopback", &err);
  if (!files) {
    std::fprintf(stderr, "spacemind run: %s\n", err.c_str());
    return sm::exit_code::kFailed;
  }
  ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", files->fastdds_profile.c_str(), 1);
  ::setenv("CYCLONEDDS_URI", files->cyclonedds_uri.c_str(), 1);
  std::printf("SpaceMind episode %s\n  task %s | satellite %s | mode %s | condition %s | domain %d\n  folder %s\n", p.episode_id.c_str(),
              p.task.c_str(), p.satellite.c_str(), p.mode.c_str(), p.condition.c_str(), p.domain, p.out.c_str());
  std::fflush(stdout);
  Watch watch;
  if (!watch.follow(p.domain, p.episode_id)) return sm::exit_code::kFailed;

  // the ground console (and its recorder) first, so that it sees the episode from its first sample
  pid_t console = -1;
  std::string console_url;
  if (o.has("console")) {
    console = start_console(self_exe, p.domain, p.out, o.get("console-port", "0"), &console_url);
    if (console < 0) return sm::exit_code::kFailed;
  }
  struct ConsoleStopper {
    pid_t pid;
    ~ConsoleStopper() {
      if (pid > 0) stop_child(pid, 10);
    }
  } console_stopper{console};

  SpawnOptions so;
  so.log = record::EpisodeFolder{p.out}.launch_log().string();
  so.keep_fd = p.lease ? p.lease->fd() : -1;  // the deployment holds the domain while it lives
  pid_t child = spawn(p.argv, so);
  if (child < 0) {
    std::perror("fork");
    return sm::exit_code::kFailed;
  }
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_interrupted = true; };
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  if (console > 0) {
    std::string why;
    const auto flying = episode_components(p.deployment);
    if (flying.starter.empty()) why = "the deployment " + p.deployment + " has no component that starts episodes (role starts_episodes)";
    if (!why.empty() || !start_through_console(console_url, flying.needed, flying.starter, 60, g_interrupted, &why)) {
      std::fprintf(stderr, "spacemind run: %s; stopping\n", why.c_str());
      stop_child(child, 30);
      return sm::exit_code::kFailed;
    }
  }
  const Ending ending = wait_for_verdict(p, watch, child);
  return report_outcome(p, watch, ending);
}

}  // namespace sm::cli
