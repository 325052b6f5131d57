// `spacemind campaign`: the paper's experiments as declarative campaign files (campaigns/*.yaml),
// run episode by episode into one SQLite database, then reported as the paper's tables.
//
// Each episode is a `spacemind run` child with its own DDS domain (a lease from the machine-wide
// allocator, handed to the child so that it stays taken until the whole deployment is gone), its
// own loopback ports (the launcher picks free ones) and its own folder. The runner holds
// <out>/runner.lock, so one runner works a database at a time; a runner killed with -9 takes its
// episodes with it (they get SIGTERM as their parent dies), and `--resume` imports any that still
// finished, runs the rest and never repeats a finished one.
#include "campaign_cmd.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "deployment.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/campaign/campaign.hpp"
#include "spacemind/domain/domain_lease.hpp"
#include "spacemind/campaign/report.hpp"
#include "spacemind/campaign/results.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/evolution/store.hpp"
#include "run_cmd.hpp"
#include "warm_session.hpp"

namespace sm::cli {

namespace fs = std::filesystem;
using nlohmann::json;
using campaign::Campaign;
using campaign::ResultsDb;
using campaign::Row;

namespace {

std::string opt(const std::multimap<std::string, std::string>& o, const std::string& k, const std::string& def = "") {
  auto it = o.find(k);
  return it == o.end() ? def : it->second;
}

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

json read_json_file(const fs::path& f) {
  std::ifstream in(f);
  auto j = json::parse(in, nullptr, false);
  return j.is_discarded() ? json() : j;
}

// The source tree this home comes from (the build tree links config/ to it); an installed home
// is its own.
fs::path source_root() {
  std::error_code ec;
  const fs::path cfg = fs::canonical(paths::home() + "/config", ec);
  return ec ? fs::path(paths::home()) : cfg.parent_path();
}

json provenance(const std::multimap<std::string, std::string>& o) {
  const std::string dir = source_root().string();
  std::string commit = capture_stdout({"git", "-C", dir, "rev-parse", "HEAD"});
  const std::string dirty = commit.empty() ? "" : capture_stdout({"git", "-C", dir, "status", "--porcelain", "--untracked-files=no"});
  json p = {{"git_commit", commit.empty() ? json(nullptr) : json(commit)}, {"git_dirty", !dirty.empty()},
            {"model", opt(o, "model", "standin")}, {"model_id", opt(o, "model-id", "")},
            {"endpoint", opt(o, "vlm-url", "the stand-in started per episode")}, {"started_at", now_s()}};
  return p;
}

struct Out {
  fs::path dir, db, episodes;
};
Out out_of(const Campaign& c, const std::multimap<std::string, std::string>& o) {
  Out r;
  r.dir = fs::absolute(opt(o, "out", "runs/campaigns/" + c.name));
  r.db = r.dir / "results.sqlite";
  r.episodes = r.dir / "episodes";
  return r;
}

// The results of a campaign: a DIR holding results.sqlite, or a campaign NAME|FILE whose default
// --out holds them (--out wins). Says why on stderr when there are none.
std::optional<std::pair<fs::path, std::unique_ptr<ResultsDb>>> open_results(const std::string& what,
                                                                           const std::multimap<std::string, std::string>& o) {
  std::error_code ec;
  fs::path f;
  if (o.count("out")) f = fs::absolute(opt(o, "out")) / "results.sqlite";
  else if (fs::exists(fs::path(what) / "results.sqlite", ec)) f = fs::absolute(what) / "results.sqlite";
  else f = fs::absolute("runs/campaigns/" + fs::path(what).stem().string()) / "results.sqlite";
  if (!fs::exists(f, ec)) {
    std::fprintf(stderr, "spacemind campaign: no results for '%s' (looked for %s; give the campaign's folder or --out)\n", what.c_str(), f.c_str());
    return std::nullopt;
  }
  return std::make_pair(f, std::make_unique<ResultsDb>(f.string()));
}

std::atomic<bool> g_stop{false};

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "-";
  char b[32];
  const long t = std::lround(s);
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

// What to tell a person about an episode that did not finish: its summary.json's named failure
// when it has one (run writes one for every episode that started), else the last line its log
// holds, quoted as it is (never interpreted: the exit code says what kind of end it was).
std::string episode_why(const std::string& folder, const std::string& log) {
  if (const auto s = record::read_summary(folder).summary; s && !s->failure.empty())
    return s->failure + (s->detail.empty() ? "" : ": " + s->detail);
  std::ifstream in(log);
  std::string last;
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) last = line;
  return last;
}

// An episode ended with a summary: the model's outcome (success or not) goes into the database.
// timing: what the runner measured (wall_s from begun_s; set-up to the first step, the first model
// call taken out; teardown after the last step), with the path's own figures added.
// False and *why (no summary.json, or one that does not match the schema) when there is none to import.
bool import_finished(ResultsDb& db, const Row& r, double begun_s, double ended_s, json timing = json::object(), std::string* why = nullptr) {
  const fs::path dir = r.folder;
  const record::SummaryRead read = record::read_summary(dir);
  const auto& summary = read.summary;
  if (!summary) {
    if (why) *why = read.present ? "the episode's summary.json cannot be read: " + read.error : "the episode ended without a summary.json";
    return false;
  }
  const record::StepStats st = record::step_stats(dir);
  if (begun_s > 0) {
    timing["wall_s"] = ended_s - begun_s;
    if (st.first_stamp_s) timing["setup_s"] = *st.first_stamp_s - begun_s - st.first_model_s.value_or(0.0);
    if (st.last_stamp_s) timing["teardown_s"] = ended_s - *st.last_stamp_s;
  }
  db.finish(r.key, record::to_json(*summary), st.stats, timing);
  return true;
}

// ------------------------------------------------------------------------------------- the worker
// `spacemind campaign worker DIR`: claims the database's episodes one after another and runs them,
// warm (one deployment for all, see warm_session.hpp) or --cold (a `spacemind run` each), until none
// is left, --max-episodes is reached, or SIGINT/SIGTERM (the episode in flight is released, not
// counted). The local executor runs --jobs of them; a Slurm array task is one.

pid_t spawn_cold(const std::string& self_exe, const std::string& campaign_name, const Row& r, int domain, int lease_fd,
                 const std::multimap<std::string, std::string>& o) {
  std::vector<std::string> argv = {self_exe, "run", "--out", r.folder, "--episode-id", campaign_name + "." + r.key, "--domain", std::to_string(domain)};
  for (auto it = r.args.begin(); it != r.args.end(); ++it) {
    argv.push_back("--set");
    argv.push_back(it.key() + "=" + it.value().get<std::string>());
  }
  for (const char* k : {"model", "vlm-url", "model-id", "timeout"})
    if (o.count(k)) argv.push_back(std::string("--") + k), argv.push_back(opt(o, k));
  SpawnOptions so;
  so.log = r.folder + ".log";
  so.own_process_group = true;       // a terminal's Ctrl-C reaches the worker only; it stops the episode itself
  so.parent_death_signal = SIGTERM;  // a worker killed with -9 takes its episode with it
  so.keep_fd = lease_fd;             // the domain stays taken while the episode lives
  return spawn(argv, so);
}

// A cold episode: its own deployment, launched and stopped by `spacemind run`.
EpisodeOutcome run_cold(const std::string& self_exe, const std::string& campaign_name, const Row& r, int domain, int lease_fd,
                        const std::multimap<std::string, std::string>& o) {
  EpisodeOutcome out;
  out.begun_s = now_s();
  out.launched = true;
  const pid_t pid = spawn_cold(self_exe, campaign_name, r, domain, lease_fd, o);
  if (pid < 0) {
    out.why = std::string("fork: ") + std::strerror(errno);
    return out;
  }
  int st = 0;
  bool signalled = false;
  while (!wait_exit(pid, &st, 0.2))
    if (g_stop && !signalled) ::kill(pid, SIGINT), signalled = true;
  out.ended_s = now_s();
  const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  if (signalled) out.kind = EpisodeOutcome::Kind::Interrupted;
  else if (sm::exit_code::judged(rc)) out.kind = EpisodeOutcome::Kind::Finished;
  else if (sm::exit_code::refused(rc)) out.kind = EpisodeOutcome::Kind::Refused, out.why = episode_why(r.folder, r.folder + ".log");
  else
    out.why = (WIFSIGNALED(st) ? "killed by signal " + std::to_string(WTERMSIG(st)) : "exit " + std::to_string(rc)) + ": " +
              episode_why(r.folder, r.folder + ".log");
  return out;
}

int cmd_worker(const std::string& dir_arg, const std::multimap<std::string, std::string>& o, const std::string& self_exe) {
  const fs::path dir = fs::absolute(dir_arg);
  std::error_code ec;
  if (!fs::exists(dir / "results.sqlite", ec)) {
    std::fprintf(stderr, "spacemind campaign worker: no results.sqlite in %s (a campaign runner registers it)\n", dir.c_str());
    return sm::exit_code::kUsage;
  }
  ResultsDb db((dir / "results.sqlite").string());
  const json meta = db.meta().value("campaign", json::object());
  const std::string name = meta.value("name", "campaign");
  const std::string deployment = paths::deployment_dir() + "/" + meta.value("deployment", std::string("episode.xml"));
  const bool evolution = meta.value("evolution", false);
  const std::string operator_script = meta.value("operator", std::string());  // lab rehearsals: a scripted operator per episode
  const bool cold = o.count("cold") > 0;
  const int attempts = std::max(1, std::atoi(opt(o, "retries", "2").c_str()) + 1);
  const std::size_t max = o.count("max-episodes") ? static_cast<std::size_t>(std::atoll(opt(o, "max-episodes").c_str())) : SIZE_MAX;
  char host[256] = "host";
  ::gethostname(host, sizeof host - 1);
  const std::string id = opt(o, "worker", std::string(host) + "-" + std::to_string(::getpid()));
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop = true; };
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  std::optional<domain::DomainLease> lease;
  for (int i = 0; i < 600 && !g_stop && !(lease = domain::DomainLease::acquire()); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // another campaign holds them all: bounded wait
  if (!lease) {
    std::fprintf(stderr, "spacemind campaign worker: no free DDS domain id (20-229 are all held)\n");
    return sm::exit_code::kTempFail;
  }
  const fs::path episodes = dir / "episodes", logs = dir / "workers";
  fs::create_directories(episodes, ec);
  fs::create_directories(logs, ec);
  const auto margs = model_args(o, false);
  std::unique_ptr<WarmSession> session;
  if (!cold) session = std::make_unique<WarmSession>(self_exe, deployment, lease->domain(), lease->fd(), (logs / (id + "-deployment")).string());
  // lab rehearsals: one scripted operator on the worker's domain for all its episodes (approvals and
  // verdicts; it measures the distance from the emulator's truth, and its verdicts say they are
  // scripted); one participant that stays, rather than a new one to discover for every episode
  pid_t op = -1;
  if (!operator_script.empty()) {
    SpawnOptions so;
    so.log = (logs / (id + "-operator.log")).string();
    so.parent_death_signal = SIGTERM;
    op = spawn({self_exe, "operator", "script", operator_script, "--domain", std::to_string(lease->domain()), "--measure-from-truth",
                "--keep-going", "--duration", "604800"},
               so);
  }
  std::printf("worker %s: %s, domain %d, %s\n", id.c_str(), dir.c_str(), lease->domain(), cold ? "cold episodes" : "warm episodes");
  std::fflush(stdout);
  std::size_t ran = 0;
  int rc = 0;
  while (!g_stop && ran < max) {
    auto row = db.claim_next(episodes.string(), lease->domain());
    if (!row) {
      const auto k = db.counts();
      if (k.pending == 0 || k.running == 0) break;  // nothing left (or nothing that can become ready)
      for (int i = 0; i < 10 && !g_stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a later round waits for this one
      continue;
    }
    ++ran;
    fs::remove_all(row->folder, ec);  // a previous attempt's leftovers (`spacemind run` creates its own)
    EpisodeOutcome r;
    // self-evolution: a group's rounds share one learned-skill workspace
    if (evolution) row->args["learned_workspace"] = (dir / "workspaces" / row->group).string();

    if (cold) {
      r = run_cold(self_exe, name, *row, lease->domain(), lease->fd(), o);
    } else {
      fs::create_directories(row->folder, ec);
      EpisodeRequest q;
      q.episode_id = name + "." + row->key;
      q.folder = row->folder;
      for (auto it = row->args.begin(); it != row->args.end(); ++it) q.args[it.key()] = it.value().get<std::string>();
      for (const auto& [k, v] : margs) q.args[k] = v;
      const double max_wall = q.args.count("max_wall_s") ? std::atof(q.args["max_wall_s"].c_str()) : 1800;
      q.timeout_s = o.count("timeout") ? std::atof(opt(o, "timeout").c_str()) : max_wall + 120;
      r = session->run(q, g_stop);
    }
    json timing = {{"path", cold ? "cold" : "warm"}, {"worker", id}, {"launched", r.launched}};
    if (evolution && !cold) timing["reflected"] = r.reflected;
    if (r.launched && !cold) timing["launch_s"] = r.launch_s;
    switch (r.kind) {
      case EpisodeOutcome::Kind::Finished:
        if (std::string why; !import_finished(db, *row, r.begun_s, r.ended_s, timing, &why)) db.infra_failure(row->key, why, attempts);
        break;
      case EpisodeOutcome::Kind::Refused:
        db.release(row->key);
        std::fprintf(stderr, "worker %s: %s was refused: %s\n", id.c_str(), row->key.c_str(), r.why.c_str());
        rc = 64;
        g_stop = true;
        break;
      case EpisodeOutcome::Kind::InfraFailure:
        db.infra_failure(row->key, r.why, attempts);
        std::fprintf(stderr, "worker %s: %s: infrastructure failure: %s\n", id.c_str(), row->key.c_str(), r.why.c_str());
        break;
      case EpisodeOutcome::Kind::Interrupted:
        db.release(row->key);
        break;
    }
    std::fflush(stderr);
  }
  if (session) session->shutdown();
  if (op > 0) stop_child(op, 5);
  std::printf("worker %s: %zu episode(s), %d deployment launch(es)\n", id.c_str(), ran, session ? session->launches() : static_cast<int>(ran));
  if (rc) return rc;
  return g_stop ? sm::exit_code::kInterrupted : sm::exit_code::kOk;
}

// ------------------------------------------------------------------------------------- the runner
// Progress from the database, whoever runs the episodes: one line per episode that ended since t0
// (and per infrastructure failure), with done/total, the running success rate and an ETA.
struct Progress {
  double t0 = now_s();
  std::size_t finished_here = 0, position = 0;  // position: episodes ended, as of the line being printed
  std::set<std::string> ended;                  // counted in position
  std::map<std::string, int> infra;             // infrastructure attempts already reported

  // What had ended before this runner started is counted, not reported.
  explicit Progress(ResultsDb& db) {
    for (const auto& r : db.rows()) {
      if (r.state == "done" || r.state == "infra_failed") ended.insert(r.key), ++position;
      infra[r.key] = r.infra_attempts;
    }
  }

  void update(ResultsDb& db) {
    for (const auto& r : db.rows()) {
      if (r.infra_attempts > infra[r.key]) {
        infra[r.key] = r.infra_attempts;
        if (r.state == "infra_failed" && ended.insert(r.key).second) ++position;
        line(db, r, "INFRASTRUCTURE FAILURE (" + r.infra_error + ")" + (r.state == "pending" ? "; to be retried" : ""));
        continue;
      }
      if (r.state != "done" || !ended.insert(r.key).second) continue;
      ++finished_here;
      ++position;
      std::string what = r.success.value_or(false) ? "SUCCESS" : "FAILURE " + (r.failure.empty() ? std::string("?") : r.failure);
      if (r.distance_m) {
        char b[48];
        std::snprintf(b, sizeof b, " %.2f m", *r.distance_m);
        what += b;
      }
      if (r.inspection_score) what += " score " + std::to_string(static_cast<int>(*r.inspection_score));
      line(db, r, what + ", " + std::to_string(r.steps_taken) + " steps");
    }
  }
  void line(ResultsDb& db, const Row& r, const std::string& what) {
    const auto k = db.counts();
    const double el = now_s() - t0;
    const double rate = finished_here > 0 ? finished_here / el : 0;
    const std::size_t left = k.pending + k.running;
    std::printf("[%4zu/%zu] %-58s %s\n           %zu/%zu succeeded (%s) | infra failures %zu | %.1f episodes/min | ETA %s\n",
                position, k.total, r.key.c_str(), what.c_str(), k.successes, k.done,
                k.done ? (std::to_string(static_cast<int>(std::lround(100.0 * k.successes / k.done))) + "%").c_str() : "-",
                k.infra_failed, rate * 60, rate > 0 ? hms(left / rate).c_str() : "-");
    std::fflush(stdout);
  }
};

std::vector<std::string> worker_options(const std::multimap<std::string, std::string>& o) {
  std::vector<std::string> a;
  for (const char* k : {"model", "vlm-url", "model-id", "timeout", "retries"})
    if (o.count(k)) a.push_back(std::string("--") + k), a.push_back(opt(o, k));
  if (o.count("cold")) a.push_back("--cold");
  return a;
}

int finish_line(const Campaign& c, ResultsDb& db, const Progress& pr, bool stopped, bool config_error, bool limited) {
  const auto k = db.counts();
  const double el = now_s() - pr.t0;
  std::printf("campaign %s: %zu/%zu done, %zu succeeded, %zu infrastructure failure(s), %zu pending; %s wall, %.1f episodes/min\n",
              c.name.c_str(), k.done, k.total, k.successes, k.infra_failed, k.pending, hms(el).c_str(),
              pr.finished_here && el > 0 ? 60.0 * pr.finished_here / el : 0.0);
  if (config_error) return sm::exit_code::kUsage;
  if (stopped) {
    std::printf("campaign: stopped; `spacemind campaign run %s --resume` continues\n", c.file.c_str());
    return sm::exit_code::kInterrupted;
  }
  return k.infra_failed || (k.pending && !limited) ? 2 : 0;
}

// --executor local: --jobs workers on this machine.
int run_local(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const std::multimap<std::string, std::string>& o) {
  const int jobs = std::max(1, std::atoi(opt(o, "jobs", "1").c_str()));
  const std::size_t limit = o.count("limit") ? static_cast<std::size_t>(std::atoll(opt(o, "limit").c_str())) : SIZE_MAX;
  sigset_t mask, old;
  sigemptyset(&mask);
  sigaddset(&mask, SIGCHLD);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  ::sigprocmask(SIG_BLOCK, &mask, &old);
  Progress pr(db);
  const auto c0 = db.counts();
  std::printf("campaign %s: %zu episodes, %zu already ended, --jobs %d (%s), results %s\n", c.name.c_str(), c0.total, c0.done + c0.infra_failed, jobs,
              o.count("cold") ? "cold: a deployment per episode" : "warm: one deployment per job", out.db.c_str());
  std::fflush(stdout);
  std::error_code ec;
  fs::create_directories(out.dir / "workers", ec);
  std::map<pid_t, int> workers;
  for (int i = 0; i < jobs; ++i) {
    std::vector<std::string> argv = {self_exe, "campaign", "worker", out.dir.string(), "--worker", "local-" + std::to_string(i + 1)};
    for (const auto& a : worker_options(o)) argv.push_back(a);
    if (limit != SIZE_MAX) {
      const std::size_t share = limit / jobs + (static_cast<std::size_t>(i) < limit % jobs ? 1 : 0);
      if (share == 0) continue;
      argv.push_back("--max-episodes");
      argv.push_back(std::to_string(share));
    }
    SpawnOptions so;
    so.log = (out.dir / "workers" / ("local-" + std::to_string(i + 1) + ".log")).string();
    so.own_process_group = true;       // Ctrl-C reaches the runner only; it stops the workers itself
    so.parent_death_signal = SIGTERM;  // a runner killed with -9 takes its workers with it
    so.signal_mask = &old;
    const pid_t pid = spawn(argv, so);
    if (pid > 0) workers[pid] = i;
  }
  bool stopping = false, config_error = false;
  while (!workers.empty()) {
    timespec ts{0, 500000000};
    siginfo_t info;
    const int sig = ::sigtimedwait(&mask, &info, &ts);
    if ((sig == SIGINT || sig == SIGTERM || g_stop) && !stopping) {
      std::printf("campaign: stopping (the running episodes are stopped cleanly; --resume continues)\n");
      std::fflush(stdout);
      for (const auto& [pid, i] : workers) ::kill(pid, SIGINT);
      stopping = true;
    }
    for (auto it = workers.begin(); it != workers.end();) {
      int st = 0;
      if (::waitpid(it->first, &st, WNOHANG) != it->first) {
        ++it;
        continue;
      }
      const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      if (rc == sm::exit_code::kUsage) {
        config_error = true;
        std::fprintf(stderr, "campaign: an episode was refused (%s); stopping - fix the campaign file\n",
                     episode_why("", (out.dir / "workers" / ("local-" + std::to_string(it->second + 1) + ".log")).string()).c_str());
        if (!stopping)
          for (const auto& [pid, i] : workers) ::kill(pid, SIGINT);
        stopping = true;
      } else if (rc != sm::exit_code::kOk && rc != sm::exit_code::kInterrupted && !stopping) {
        std::fprintf(stderr, "campaign: worker local-%d ended with %s (see %s)\n", it->second + 1,
                     WIFSIGNALED(st) ? ("signal " + std::to_string(WTERMSIG(st))).c_str() : ("exit " + std::to_string(rc)).c_str(),
                     (out.dir / "workers").c_str());
      }
      it = workers.erase(it);
    }
    pr.update(db);
  }
  ::sigprocmask(SIG_SETMASK, &old, nullptr);
  // a worker that died mid-episode leaves it running: not an attempt of the model
  for (const auto& r : db.running()) db.release(r.key);
  pr.update(db);
  return finish_line(c, db, pr, stopping || g_stop, config_error, limit != SIZE_MAX);
}

// --executor slurm: the campaign as a Slurm job array; each array task is one worker (a warm batch of
// --batch episodes, or one episode each with --cold), writing into the same database. The runner
// shows progress from the database until the array is gone, submits the retries of
// infrastructure failures as another array, and on Ctrl-C cancels the array (its tasks release
// their episodes). A runner that was killed finds its array again (slurm/job) on --resume.
bool slurm_job_alive(const std::string& job) {
  return !job.empty() && !capture_stdout({"squeue", "--noheader", "--jobs", job, "--format", "%i"}).empty();
}

int run_slurm(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const std::multimap<std::string, std::string>& o) {
  const int jobs = std::max(1, std::atoi(opt(o, "jobs", "1").c_str()));
  const int rounds = std::max(1, std::atoi(opt(o, "retries", "2").c_str()) + 1);
  const fs::path sdir = out.dir / "slurm";
  std::error_code ec;
  fs::create_directories(sdir, ec);
  for (const std::string& p : {self_exe, out.dir.string()})
    if (p.find('\'') != std::string::npos) {
      std::fprintf(stderr, "spacemind campaign: a path with a quote cannot go into a batch script: %s\n", p.c_str());
      return sm::exit_code::kUsage;
    }
  if (capture_stdout({"sbatch", "--version"}).empty()) {
    std::fprintf(stderr, "spacemind campaign: --executor slurm needs sbatch and squeue (Slurm's client commands) on PATH\n");
    return 1;
  }
  Progress pr(db);
  std::string job;
  {
    std::ifstream in(sdir / "job");
    std::getline(in, job);
    if (!slurm_job_alive(job)) job.clear();
    else std::printf("campaign %s: following Slurm job %s, still in the queue\n", c.name.c_str(), job.c_str());
  }
  bool stopping = false;
  for (int submitted = 0; !stopping;) {
    if (job.empty()) {
      const auto k = db.counts();
      if (k.pending == 0 || submitted >= rounds) break;
      const std::size_t batch = o.count("batch") ? std::max<std::size_t>(1, std::atoll(opt(o, "batch").c_str()))
                                : o.count("cold")  ? 1
                                                   : (k.pending + jobs - 1) / jobs;
      const std::size_t tasks = (k.pending + batch - 1) / batch;
      std::string cmd = "exec '" + self_exe + "' campaign worker '" + out.dir.string() +
                        "' --worker slurm-${SLURM_ARRAY_JOB_ID}-${SLURM_ARRAY_TASK_ID} --max-episodes " + std::to_string(batch);
      for (const auto& a : worker_options(o)) cmd += " '" + a + "'";
      const std::string script = "#!/bin/sh\n#SBATCH --job-name=spacemind-" + c.name + "\n#SBATCH --array=0-" + std::to_string(tasks - 1) + "%" +
                                 std::to_string(jobs) + "\n#SBATCH --ntasks=1\n#SBATCH --output=" + (sdir / "%A_%a.log").string() + "\n" + cmd + "\n";
      std::string werr;
      const std::string file = (sdir / ("campaign-" + std::to_string(submitted + 1) + ".sbatch")).string();
      if (!files::write_atomic(file, script, &werr)) {
        std::fprintf(stderr, "spacemind campaign: %s\n", werr.c_str());
        return 1;
      }
      job = capture_stdout({"sbatch", "--parsable", file});
      job = job.substr(0, job.find(';'));
      if (job.empty() || job.find_first_not_of("0123456789") != std::string::npos) {
        std::fprintf(stderr, "spacemind campaign: sbatch did not take %s (is slurmctld up?)\n", file.c_str());
        return 1;
      }
      files::write_atomic((sdir / "job").string(), job + "\n", &werr);
      ++submitted;
      std::printf("campaign %s: %zu pending episode(s) as Slurm job %s: %zu array task(s) of up to %zu, %d at once\n", c.name.c_str(), k.pending,
                  job.c_str(), tasks, batch, jobs);
      std::fflush(stdout);
    }
    while (slurm_job_alive(job)) {
      for (int i = 0; i < 10 && !g_stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the queue: nothing to wait on
      pr.update(db);
      if (g_stop && !stopping) {
        std::printf("campaign: stopping: cancelling Slurm job %s (its tasks release their episodes; --resume continues)\n", job.c_str());
        std::fflush(stdout);
        capture_stdout({"scancel", job});
        stopping = true;
      }
    }
    job.clear();
    pr.update(db);
  }
  for (const auto& r : db.running()) db.release(r.key);  // a task killed mid-episode
  pr.update(db);
  return finish_line(c, db, pr, stopping, false, false);
}

int cmd_run(const std::string& target, const std::multimap<std::string, std::string>& o, const std::string& self_exe) {
  const std::string file = campaign::resolve(target);
  auto known = campaign::Known::shipped();
  std::string err;
  auto c = campaign::load(file, known, &err);
  if (!c) {
    std::fprintf(stderr, "spacemind campaign: %s", err.c_str());
    return sm::exit_code::kUsage;
  }
  const std::string deployment = paths::deployment_dir() + "/" + c->deployment;
  std::error_code ec;
  if (!fs::exists(deployment, ec)) {
    std::fprintf(stderr, "spacemind campaign: %s needs the deployment %s, which this installation does not have\n", c->name.c_str(), deployment.c_str());
    return 2;
  }
  {  // every arg the file sets must be one the deployment declares
    auto d = load_deployment(deployment, Registry::instance());
    if (d.deployment) {
      for (const auto& a : d.deployment->args) known.args.push_back(a.name);
      c = campaign::load(file, known, &err);
      if (!c) {
        std::fprintf(stderr, "spacemind campaign: %s", err.c_str());
        return sm::exit_code::kUsage;
      }
    }
  }
  const std::string executor = opt(o, "executor", "local");
  if (executor != "local" && executor != "slurm") {
    std::fprintf(stderr, "spacemind campaign: unknown executor '%s' (local or slurm)\n", executor.c_str());
    return sm::exit_code::kUsage;
  }
  const Out out = out_of(*c, o);
  fs::create_directories(out.episodes, ec);
  if (ec) {
    std::fprintf(stderr, "spacemind campaign: cannot create %s: %s\n", out.episodes.c_str(), ec.message().c_str());
    return 1;
  }
  // one runner per database
  const std::string lock = (out.dir / "runner.lock").string();
  int lfd = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lfd < 0 || ::flock(lfd, LOCK_EX | LOCK_NB) != 0) {
    std::fprintf(stderr, "spacemind campaign: another runner is working %s (it holds %s)\n", out.dir.c_str(), lock.c_str());
    return 1;
  }
  const bool existed = fs::exists(out.db, ec);
  ResultsDb db(out.db.string());
  const auto before = db.counts();
  if (existed && before.total > 0 && !o.count("resume")) {
    std::fprintf(stderr, "spacemind campaign: %s already holds %zu episode(s) of this campaign; --resume continues it, or choose another --out\n",
                 out.db.c_str(), before.total);
    return 1;
  }
  if (const std::string why = db.register_campaign(*c, provenance(o)); !why.empty()) {
    std::fprintf(stderr, "spacemind campaign: %s: %s\n", out.db.c_str(), why.c_str());
    return 1;
  }
  // episodes a killed runner left 'running': imported if they finished, else run again (unless a
  // Slurm array of this campaign is still in the queue: its tasks are running them)
  std::string slurm_job;
  {
    std::ifstream in(out.dir / "slurm" / "job");
    std::getline(in, slurm_job);
  }
  const bool attached = executor == "slurm" && slurm_job_alive(slurm_job);
  for (const auto& r : attached ? std::vector<Row>{} : db.running()) {
    // its processes may still be shutting down (they hold the episode's domain until they are gone)
    if (r.domain >= 0 && !domain::DomainLease::wait_free(r.domain, 60)) {
      std::fprintf(stderr, "spacemind campaign: %s is still running (its domain %d is held); try again when it has stopped\n", r.key.c_str(), r.domain);
      return 1;
    }
    if (import_finished(db, r, 0, 0)) {
      std::printf("campaign: %s had finished before the runner stopped; imported\n", r.key.c_str());
    } else {
      fs::remove_all(r.folder, ec);
      db.release(r.key);
    }
  }
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop = true; };
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  if (executor == "slurm") return run_slurm(self_exe, *c, out, db, o);
  return run_local(self_exe, *c, out, db, o);
}

int cmd_status(const std::string& target, const std::multimap<std::string, std::string>& o) {
  auto opened = open_results(target, o);
  if (!opened) return 1;
  auto& [f, dbp] = *opened;
  ResultsDb& db = *dbp;
  const auto meta = db.meta();
  const auto k = db.counts();
  const auto rows = db.rows();
  std::printf("campaign %s (%s)\n  results %s\n", meta.value("campaign", json::object()).value("name", "?").c_str(),
              meta.value("campaign", json::object()).value("file", "?").c_str(), f.c_str());
  const auto prov = meta.value("provenance", json::object());
  std::printf("  commit %s%s | model %s | endpoint %s\n", prov.value("git_commit", json("unknown")).is_string() ? prov["git_commit"].get<std::string>().c_str() : "unknown",
              prov.value("git_dirty", false) ? " (with uncommitted changes)" : "", prov.value("model", "?").c_str(), prov.value("endpoint", "?").c_str());
  std::printf("  %zu episodes: %zu done (%zu succeeded, %s), %zu running, %zu pending, %zu infrastructure failures\n", k.total, k.done, k.successes,
              k.done ? (std::to_string(static_cast<int>(std::lround(100.0 * k.successes / k.done))) + "%").c_str() : "-", k.running, k.pending,
              k.infra_failed);
  for (const auto& r : rows)
    if (r.state == "infra_failed" || (r.state == "pending" && r.infra_attempts > 0))
      std::printf("  infrastructure: %s (%d attempt(s)): %s\n", r.key.c_str(), r.infra_attempts, r.infra_error.c_str());
  for (const auto& r : rows)
    if (r.state == "running") std::printf("  running: %s (domain %d)\n", r.key.c_str(), r.domain);
  return 0;
}

// The project's shared data (the reference's results): $SPACEMIND_SHARED, else shared/ beside the
// source tree this home comes from.
std::optional<fs::path> shared_dir() {
  std::error_code ec;
  if (const char* e = std::getenv("SPACEMIND_SHARED"); e && *e) return fs::path(e);
  const fs::path beside = source_root().parent_path() / "shared";
  if (fs::is_directory(beside, ec)) return beside;
  return std::nullopt;
}

std::vector<json> reference_phase_e() {
  std::vector<json> out;
  const auto dir = shared_dir();
  if (!dir) return out;
  std::ifstream in(*dir / "reference/data/config/phase_e_results.jsonl");
  for (std::string line; std::getline(in, line);) {
    auto j = json::parse(line, nullptr, false);
    if (j.is_object()) out.push_back(j);
  }
  return out;
}

int cmd_report(const std::string& target, const std::multimap<std::string, std::string>& o) {
  auto opened = open_results(target, o);
  if (!opened) return 1;
  auto& [f, dbp] = *opened;
  ResultsDb& db = *dbp;
  const auto rows = db.rows();
  auto rep = campaign::make_report(db.meta(), rows, read_json_file(paths::config_file("manifest.json")),
                                   read_json_file(paths::home() + "/campaigns/published/paper.json"), reference_phase_e());
  const fs::path dir = f.parent_path() / "report";
  std::error_code ec;
  fs::create_directories(dir, ec);
  // self-evolution: what each group's workspace learned, and its audit trail in numbers
  const fs::path workspaces = f.parent_path() / "workspaces";
  if (db.meta().value("campaign", json::object()).value("evolution", false) && fs::is_directory(workspaces, ec)) {
    campaign::Table t{"learned_skills", "Learned skills per group (workspaces/<group>; `spacemind skills list|diff|audit` shows the rest)",
                      {"group", "skill", "version", "source", "status", "applied in", "succeeded after", "trigger"}, {}, ""};
    campaign::Table a{"mutation_audit", "Mutation audit per group (every proposal, rejects included)",
                      {"group", "proposals", "applied", "no_change", "rejected", "rejections by reason", "disabled by outcome"}, {}, ""};
    std::vector<fs::path> groups;
    for (const auto& e : fs::directory_iterator(workspaces, ec))
      if (fs::exists(e.path() / "workspace.json")) groups.push_back(e.path());
    std::sort(groups.begin(), groups.end());
    for (const auto& g : groups) {
      evolution::LearnedStore store(g.string(), evolution::LearnedStore::bound_task(g.string()));
      const auto outcomes = store.outcomes();
      for (const auto& s : store.learned()) {
        int applied = 0, ok = 0;
        for (const auto& o : outcomes)
          for (const auto& x : o.value("applied", json::array()))
            if (x.value("name", "") == s.name) ++applied, ok += o.value("success", false) ? 1 : 0;
        t.rows.push_back({g.filename().string(), s.name, std::to_string(s.version), s.source, s.status, std::to_string(applied) + " episode(s)",
                          std::to_string(ok) + "/" + std::to_string(applied), s.trigger_condition.substr(0, 80)});
      }
      int proposals = 0, applied = 0, none = 0, rejected = 0, disabled = 0;
      std::map<std::string, int> why;
      for (const auto& e : store.audit()) {
        if (!e.contains("verdict")) continue;  // an operator's revert
        if (e.value("origin", "") == "outcome") ++disabled;
        if (e.value("origin", "") != "reflection") continue;  // outcome-driven disables and the operator's commands
        ++proposals;
        const std::string code = e["verdict"].value("code", "");
        if (code == "no_change") ++none;
        else if (e["verdict"].value("accepted", false)) ++applied;
        else ++rejected, ++why[code];
      }
      std::string reasons;
      for (const auto& [k, n] : why) reasons += (reasons.empty() ? "" : ", ") + k + " " + std::to_string(n);
      a.rows.push_back({g.filename().string(), std::to_string(proposals), std::to_string(applied), std::to_string(none), std::to_string(rejected),
                        reasons.empty() ? "-" : reasons, std::to_string(disabled)});
    }
    rep.tables.push_back(t);
    rep.tables.push_back(a);
  }
  std::string werr;
  for (const auto& t : rep.tables)
    if (!files::write_atomic((dir / (t.name + ".csv")).string(), t.csv(), &werr)) std::fprintf(stderr, "campaign report: %s\n", werr.c_str());
  std::string plots_note;
  for (const auto& p : rep.plots) {
    const std::string data = (dir / (p.name + ".dat")).string(), gp = (dir / (p.name + ".gp")).string(), svg = (dir / (p.name + ".svg")).string();
    files::write_atomic(data, p.data(), &werr);
    files::write_atomic(gp, p.gnuplot(data, svg + ".tmp"), &werr);
    const std::string r = capture_stdout({"gnuplot", gp});
    if (fs::exists(svg + ".tmp", ec) && fs::file_size(svg + ".tmp", ec) > 0) {
      fs::rename(svg + ".tmp", svg, ec);
    } else {
      plots_note += "  " + p.name + ": gnuplot did not draw it (is gnuplot installed?); its data is " + data + "\n";
    }
  }
  const std::string md = rep.markdown();
  files::write_atomic((dir / "report.md").string(), md, &werr);
  std::fputs(md.c_str(), stdout);
  std::printf("report: %s (report.md, one CSV per table, SVG plots)\n%s", dir.c_str(), plots_note.c_str());
  return 0;
}

}  // namespace

int cmd_campaign(const std::vector<std::string>& pos, const std::multimap<std::string, std::string>& o, const std::string& self_exe) {
  const std::string action = pos.empty() ? "" : pos[0];
  if (action == "list") {
    for (const auto& n : campaign::shipped_names()) {
      std::string err;
      auto c = campaign::load(campaign::resolve(n), campaign::Known::shipped(), &err);
      std::printf("%-18s %4s episodes  %s\n", n.c_str(), c ? std::to_string(c->episodes.size()).c_str() : "?",
                  c ? c->description.c_str() : ("(does not load: " + err.substr(0, err.find('\n')) + ")").c_str());
    }
    return 0;
  }
  if (pos.size() != 2 || (action != "run" && action != "status" && action != "report" && action != "worker")) {
    std::fprintf(stderr,
                 "usage: spacemind campaign list\n"
                 "       spacemind campaign run NAME|FILE [--jobs N] [--executor local|slurm] [--cold] [--batch N] [--resume] [--out DIR]\n"
                 "                                        [--retries N] [--model ALIAS] [--vlm-url URL] [--model-id ID] [--limit N]\n"
                 "       spacemind campaign worker DIR [--cold] [--max-episodes N] [--worker ID] (what each job runs)\n"
                 "       spacemind campaign status NAME|DIR [--out DIR]\n"
                 "       spacemind campaign report NAME|DIR [--out DIR]\n");
    return sm::exit_code::kUsage;
  }
  if (action == "run") return cmd_run(pos[1], o, self_exe);
  if (action == "worker") return cmd_worker(pos[1], o, self_exe);
  if (action == "status") return cmd_status(pos[1], o);
  return cmd_report(pos[1], o);
}

}  // namespace sm::cli
