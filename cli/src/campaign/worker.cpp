#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <thread>

#include "campaign_run.hpp"
#include "child_process.hpp"
#include "run_cmd.hpp"
#include "spacemind/domain/domain_lease.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/paths.hpp"
#include "warm_session.hpp"

namespace sm::cli::campaign_run {

// `spacemind campaign worker DIR`: claims the database's episodes one after another and runs them,
// warm (one deployment for all, see warm_session.hpp) or --cold (a `spacemind run` each), until none
// is left, --max-episodes is reached, or SIGINT/SIGTERM (the episode in flight is released, not
// counted). The local executor runs --jobs of them; a Slurm array task is one.

namespace {

pid_t spawn_cold(const std::string& self_exe, const std::string& campaign_name, const Row& r, int domain, int lease_fd, const Parsed& o) {
  std::vector<std::string> argv = {
      self_exe, "run", "--out", r.folder, "--episode-id", campaign_name + "." + r.key, "--domain", std::to_string(domain)};
  for (auto it = r.args.begin(); it != r.args.end(); ++it) {
    argv.push_back("--set");
    argv.push_back(it.key() + "=" + it.value().get<std::string>());
  }
  for (const char* k : {"model", "vlm-url", "model-id", "timeout"})
    if (o.has(k)) argv.push_back(std::string("--") + k), argv.push_back(o.get(k));
  SpawnOptions so;
  so.log = r.folder + ".log";
  so.own_process_group = true;       // a terminal's Ctrl-C reaches the worker only; it stops the episode itself
  so.parent_death_signal = SIGTERM;  // a worker killed with -9 takes its episode with it
  so.keep_fd = lease_fd;             // the domain stays taken while the episode lives
  return spawn(argv, so);
}

// A cold episode: its own deployment, launched and stopped by `spacemind run`.
EpisodeOutcome run_cold(const std::string& self_exe, const std::string& campaign_name, const Row& r, int domain, int lease_fd,
                        const Parsed& o) {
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
  if (signalled)
    out.kind = EpisodeOutcome::Kind::Interrupted;
  else if (sm::exit_code::judged(rc))
    out.kind = EpisodeOutcome::Kind::Finished;
  else if (sm::exit_code::refused(rc))
    out.kind = EpisodeOutcome::Kind::Refused, out.why = episode_why(r.folder, r.folder + ".log");
  else
    out.why = (WIFSIGNALED(st) ? "killed by signal " + std::to_string(WTERMSIG(st)) : "exit " + std::to_string(rc)) + ": " +
              episode_why(r.folder, r.folder + ".log");
  return out;
}

// Where a worker's episodes come from and where their ends go.
class EpisodeSource {
 public:
  virtual ~EpisodeSource() = default;
  virtual json meta() const = 0;  // the campaign's facts: name, deployment, evolution, operator
  // The next episode, claimed for this worker; nullopt when none is left for it.
  virtual std::optional<Row> next(int domain) = 0;
  // False: stop (the episode was refused, a configuration error). A result that cannot be kept is an error too.
  virtual bool report(const Row& row, const EpisodeOutcome& r, const json& timing) = 0;
};

// A worker on the runner's host: the database.
class DbSource : public EpisodeSource {
 public:
  DbSource(const fs::path& dir, int attempts, std::string who)
      : db_((dir / "results.sqlite").string()), episodes_(dir / "episodes"), attempts_(attempts), who_(std::move(who)) {}
  json meta() const override { return db_.meta().value("campaign", json::object()); }
  std::optional<Row> next(int domain) override {
    while (!g_stop) {
      if (auto row = db_.claim_next(episodes_.string(), domain)) return row;
      const auto k = db_.counts();
      if (k.pending == 0 || k.running == 0) return std::nullopt;  // nothing left (or nothing that can become ready)
      for (int i = 0; i < 10 && !g_stop; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a later round waits for this one
    }
    return std::nullopt;
  }
  bool report(const Row& row, const EpisodeOutcome& r, const json& timing) override {
    return record_outcome(db_, row, r, timing, attempts_, who_);
  }

 private:
  ResultsDb db_;
  fs::path episodes_;
  int attempts_;
  std::string who_;
};

// A Slurm array task on any node: its assignment file, one result file per episode.
class FileSource : public EpisodeSource {
 public:
  FileSource(Assignment a, fs::path results, std::string who) : a_(std::move(a)), results_(std::move(results)), who_(std::move(who)) {}
  json meta() const override { return a_.campaign; }
  std::optional<Row> next(int domain) override {
    if (g_stop || at_ >= a_.episodes.size()) return std::nullopt;
    Row r = a_.episodes[at_++];
    r.domain = domain;
    return r;
  }
  bool report(const Row& row, const EpisodeOutcome& r, const json& timing) override {
    std::string err;
    if (!write_result(results_, row, r, timing, who_, &err)) {
      std::fprintf(stderr, "worker %s: %s: its result cannot be written: %s\n", who_.c_str(), row.key.c_str(), err.c_str());
      return false;
    }
    if (r.kind == EpisodeOutcome::Kind::Refused)
      std::fprintf(stderr, "worker %s: %s was refused: %s\n", who_.c_str(), row.key.c_str(), r.why.c_str());
    return r.kind != EpisodeOutcome::Kind::Refused;
  }

 private:
  Assignment a_;
  std::size_t at_ = 0;
  fs::path results_;
  std::string who_;
};

std::unique_ptr<EpisodeSource> open_source(const fs::path& dir, const Parsed& o, const std::string& id, int attempts) {
  std::error_code ec;
  if (o.has("assignment")) {
    std::string err;
    auto a = read_assignment(o.get("assignment"), &err);
    if (!a) {
      std::fprintf(stderr, "spacemind campaign worker: %s\n", err.c_str());
      return nullptr;
    }
    return std::make_unique<FileSource>(std::move(*a), dir / "slurm" / "results", id);
  }
  if (!fs::exists(dir / "results.sqlite", ec)) {
    std::fprintf(stderr, "spacemind campaign worker: no results.sqlite in %s (a campaign runner registers it)\n", dir.c_str());
    return nullptr;
  }
  return std::make_unique<DbSource>(dir, attempts, id);
}

}  // namespace

int cmd_worker(const std::string& dir_arg, const Parsed& o, const std::string& self_exe) {
  const fs::path dir = fs::absolute(dir_arg);
  std::error_code ec;
  const bool cold = o.has("cold");
  const int attempts = static_cast<int>(o.integer("retries", 2)) + 1;
  const std::size_t max = o.has("max-episodes") ? static_cast<std::size_t>(o.integer("max-episodes")) : SIZE_MAX;
  const std::string host = this_host();
  const std::string id = o.get("worker", host + "-" + std::to_string(::getpid()));
  const auto source = open_source(dir, o, id, attempts);
  if (!source) return sm::exit_code::kUsage;
  const json meta = source->meta();
  const std::string name = meta.value("name", "campaign");
  const std::string deployment = paths::deployment_dir() + "/" + meta.value("deployment", std::string("episode.xml"));
  const bool evolution = meta.value("evolution", false);
  const std::string operator_script = meta.value("operator", std::string());  // lab rehearsals: a scripted operator per episode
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
  const fs::path logs = dir / "workers";
  fs::create_directories(dir / "episodes", ec);
  fs::create_directories(logs, ec);
  const auto margs = model_args(o, false);
  std::unique_ptr<WarmSession> session;
  if (!cold)
    session = std::make_unique<WarmSession>(self_exe, deployment, lease->domain(), lease->fd(), (logs / (id + "-deployment")).string());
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
  std::printf("worker %s on %s: %s, domain %d, %s%s\n", id.c_str(), host.c_str(), dir.c_str(), lease->domain(),
              cold ? "cold episodes" : "warm episodes", o.has("assignment") ? ", results as files" : "");
  std::fflush(stdout);
  std::size_t ran = 0;
  int rc = 0;
  while (!g_stop && ran < max) {
    auto row = source->next(lease->domain());
    if (!row) break;
    ++ran;
    std::printf("worker %s: episode %s (attempt %d)\n", id.c_str(), row->key.c_str(), row->attempts);
    std::fflush(stdout);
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
      const double max_wall = q.args.count("max_wall_s") ? number_or(q.args["max_wall_s"], 1800) : 1800;
      q.timeout_s = o.has("timeout") ? o.number("timeout") : max_wall + 120;
      r = session->run(q, g_stop);
    }
    json timing = {{"path", cold ? "cold" : "warm"}, {"worker", id}, {"host", host}, {"launched", r.launched}};
    if (evolution && !cold) timing["reflected"] = r.reflected;
    if (r.launched && !cold) timing["launch_s"] = r.launch_s;
    if (!source->report(*row, r, timing)) {
      rc = sm::exit_code::kUsage;
      g_stop = true;
    }
    std::fflush(stderr);
  }
  if (session) session->shutdown();
  if (op > 0) stop_child(op, 5);
  std::printf("worker %s: %zu episode(s), %d deployment launch(es)\n", id.c_str(), ran,
              session ? session->launches() : static_cast<int>(ran));
  if (rc) return rc;
  return g_stop ? sm::exit_code::kInterrupted : sm::exit_code::kOk;
}

}  // namespace sm::cli::campaign_run
