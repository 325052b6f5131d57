#include <signal.h>
#include <sys/wait.h>

#include <cstdint>
#include <cstdio>
#include <ctime>
#include <map>

#include "campaign_run.hpp"
#include "child_process.hpp"
#include "spacemind/exit_codes.hpp"

namespace sm::cli::campaign_run {

// --executor local: --jobs workers on this machine.
int run_local(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const Parsed& o) {
  const int jobs = static_cast<int>(o.integer("jobs", 1));
  const std::size_t limit = o.has("limit") ? static_cast<std::size_t>(o.integer("limit")) : SIZE_MAX;
  sigset_t mask, old;
  sigemptyset(&mask);
  sigaddset(&mask, SIGCHLD);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  ::sigprocmask(SIG_BLOCK, &mask, &old);
  Progress pr(db);
  const auto c0 = db.counts();
  std::printf("campaign %s: %zu episodes, %zu already ended, --jobs %d (%s), results %s\n", c.name.c_str(), c0.total,
              c0.done + c0.infra_failed, jobs, o.has("cold") ? "cold: a deployment per episode" : "warm: one deployment per job",
              out.db.c_str());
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

}  // namespace sm::cli::campaign_run
