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
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "deployment.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/campaign/campaign.hpp"
#include "spacemind/campaign/domain_lease.hpp"
#include "spacemind/campaign/report.hpp"
#include "spacemind/campaign/results.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/paths.hpp"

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

struct StepStats {
  json stats = json::object();
  std::optional<double> first_stamp_s, first_model_s, last_stamp_s;
};
StepStats step_stats(const fs::path& steps_file) {
  StepStats s;
  std::ifstream in(steps_file);
  std::map<std::string, int> tools;
  int n = 0, refused = 0;
  double model_sum = 0, prompt_sum = 0;
  std::vector<double> model;
  for (std::string line; std::getline(in, line);) {
    auto j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) continue;
    ++n;
    const std::string tool = j.value("tool", "");
    ++tools[tool.empty() ? "(no action)" : tool];
    if (!tool.empty() && !j.value("tool_ok", true)) ++refused;
    if (j.contains("model_latency_s") && j["model_latency_s"].is_number()) {
      model.push_back(j["model_latency_s"].get<double>());
      model_sum += model.back();
    }
    if (j.contains("prompt_bytes") && j["prompt_bytes"].is_number()) prompt_sum += j["prompt_bytes"].get<double>();
    if (j.contains("stamp_ns") && j["stamp_ns"].is_number()) {
      const double t = j["stamp_ns"].get<double>() / 1e9;
      if (!s.first_stamp_s) {
        s.first_stamp_s = t;
        if (!model.empty()) s.first_model_s = model.back();
      }
      s.last_stamp_s = t;
    }
  }
  std::sort(model.begin(), model.end());
  s.stats = {{"records", n}, {"tools", tools}, {"refused_or_failed", refused},
             {"model_latency_mean_s", n && !model.empty() ? json(model_sum / model.size()) : json(nullptr)},
             {"model_latency_median_s", model.empty() ? json(nullptr) : json(model[model.size() / 2])},
             {"prompt_bytes_mean", n ? json(prompt_sum / n) : json(nullptr)}};
  return s;
}

volatile sig_atomic_t g_stop = 0;

struct Child {
  pid_t pid;
  Row row;
  campaign::DomainLease lease;
  double spawned_s;
};

pid_t spawn_episode(const std::string& self_exe, const Campaign& c, const Row& r, int domain, int lease_fd,
                    const std::multimap<std::string, std::string>& o, const sigset_t& old_mask) {
  std::vector<std::string> argv = {self_exe, "run", "--out", r.folder, "--episode-id", c.name + "." + r.key, "--domain", std::to_string(domain)};
  for (auto it = r.args.begin(); it != r.args.end(); ++it) {
    argv.push_back("--set");
    argv.push_back(it.key() + "=" + it.value().get<std::string>());
  }
  for (const char* k : {"model", "vlm-url", "model-id", "timeout"})
    if (o.count(k)) argv.push_back(std::string("--") + k), argv.push_back(opt(o, k));
  SpawnOptions so;
  so.log = r.folder + ".log";
  so.own_process_group = true;       // Ctrl-C reaches the runner only; it stops the episodes itself
  so.parent_death_signal = SIGTERM;  // a runner killed with -9 takes its episodes with it
  so.keep_fd = lease_fd;             // the domain stays taken while the episode lives
  so.signal_mask = &old_mask;
  return spawn(argv, so);
}

std::string last_outcome_line(const std::string& log) {
  std::ifstream in(log);
  std::string last, outcome;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("OUTCOME", 0) == 0) outcome = line;
    if (!line.empty()) last = line;
  }
  return outcome.empty() ? last : outcome;
}

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "-";
  char b[32];
  const long t = std::lround(s);
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

// An episode ended with a summary: the model's outcome (success or not) goes into the database.
bool import_finished(ResultsDb& db, const Row& r, double spawned_s, double ended_s) {
  const fs::path dir = r.folder;
  json summary = read_json_file(dir / "summary.json");
  if (!summary.is_object() || !summary.contains("success")) return false;
  StepStats st = step_stats(dir / "steps.jsonl");
  json timing = json::object();
  if (spawned_s > 0) {
    timing["wall_s"] = ended_s - spawned_s;
    if (st.first_stamp_s) timing["setup_s"] = *st.first_stamp_s - spawned_s - st.first_model_s.value_or(0.0);
    if (st.last_stamp_s) timing["teardown_s"] = ended_s - *st.last_stamp_s;
  }
  db.finish(r.key, summary, st.stats, timing);
  return true;
}

int run_local(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const std::multimap<std::string, std::string>& o) {
  const int jobs = std::max(1, std::atoi(opt(o, "jobs", "1").c_str()));
  const int attempts = std::max(1, std::atoi(opt(o, "retries", "2").c_str()) + 1);
  const std::size_t limit = o.count("limit") ? static_cast<std::size_t>(std::atoll(opt(o, "limit").c_str())) : SIZE_MAX;

  sigset_t mask, old;
  sigemptyset(&mask);
  sigaddset(&mask, SIGCHLD);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  ::sigprocmask(SIG_BLOCK, &mask, &old);

  std::vector<Child> children;
  const auto c0 = db.counts();
  const std::size_t total = c0.total, already = c0.done + c0.infra_failed;
  std::size_t started = 0, finished_here = 0, config_error = 0;
  const double t0 = now_s();
  bool stopping = false;
  auto progress = [&](const Row& r, const std::string& what) {
    const auto k = db.counts();
    const double el = now_s() - t0;
    const double rate = finished_here > 0 ? finished_here / el : 0;
    const std::size_t left = k.pending + k.running;
    std::printf("[%4zu/%zu] %-58s %s\n           %zu/%zu succeeded (%s) | infra failures %zu | %.1f episodes/min | ETA %s\n",
                k.done + k.infra_failed, total, r.key.c_str(), what.c_str(), k.successes, k.done,
                k.done ? (std::to_string(static_cast<int>(std::lround(100.0 * k.successes / k.done))) + "%").c_str() : "-",
                k.infra_failed, rate * 60, rate > 0 ? hms(left / rate * 1.0).c_str() : "-");
    std::fflush(stdout);
  };
  std::printf("campaign %s: %zu episodes, %zu already ended, --jobs %d, results %s\n", c.name.c_str(), total, already, jobs, out.db.c_str());
  std::fflush(stdout);
  while (true) {
    while (!stopping && !g_stop && static_cast<int>(children.size()) < jobs && started < limit) {
      auto lease = campaign::DomainLease::acquire();
      if (!lease) {
        std::fprintf(stderr, "campaign: no free DDS domain id (all of 20-229 are held); waiting for one\n");
        break;
      }
      auto row = db.claim_next(out.episodes.string(), lease->domain());
      if (!row) break;
      std::error_code ec;
      fs::remove_all(row->folder, ec);  // a previous attempt's leftovers
      fs::create_directories(out.episodes, ec);
      const double t = now_s();
      pid_t pid = spawn_episode(self_exe, c, *row, lease->domain(), lease->fd(), o, old);
      if (pid < 0) {
        db.infra_failure(row->key, std::string("fork: ") + std::strerror(errno), attempts);
        continue;
      }
      ++started;
      children.push_back(Child{pid, *row, std::move(*lease), t});
    }
    if (children.empty()) break;
    timespec ts{1, 0};
    siginfo_t info;
    const int sig = ::sigtimedwait(&mask, &info, &ts);
    if (sig == SIGINT || sig == SIGTERM) {
      if (!stopping) {
        std::printf("campaign: stopping (%d running episode(s) are stopped cleanly; --resume continues)\n", static_cast<int>(children.size()));
        std::fflush(stdout);
        for (auto& ch : children) ::kill(ch.pid, SIGINT);
      }
      stopping = true;
    }
    for (auto it = children.begin(); it != children.end();) {
      int st = 0;
      if (::waitpid(it->pid, &st, WNOHANG) != it->pid) {
        ++it;
        continue;
      }
      const double ended = now_s();
      const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      const Row& r = it->row;
      if ((rc == 0 || rc == 3) && import_finished(db, r, it->spawned_s, ended)) {
        ++finished_here;
        const json s = read_json_file(fs::path(r.folder) / "summary.json");
        std::string what = s.value("success", false) ? "SUCCESS" : "FAILURE " + s.value("failure", std::string("?"));
        if (s.contains("final_surface_distance_m") && s["final_surface_distance_m"].is_number()) {
          char b[48];
          std::snprintf(b, sizeof b, " %.2f m", s["final_surface_distance_m"].get<double>());
          what += b;
        }
        if (s.contains("inspection_score") && s["inspection_score"].is_number()) what += " score " + std::to_string(static_cast<int>(s["inspection_score"].get<double>()));
        progress(r, what + ", " + std::to_string(s.value("steps", 0)) + " steps");
      } else if (stopping) {
        db.release(r.key);  // interrupted: not an attempt
      } else if (rc == 64 || rc == 2) {
        ++config_error;
        db.release(r.key);
        std::fprintf(stderr, "campaign: %s was refused (%s); stopping - fix the campaign file\n", r.key.c_str(),
                     last_outcome_line(r.folder + ".log").c_str());
        stopping = true;
        for (auto& ch : children) ::kill(ch.pid, SIGINT);
      } else {
        const std::string why = (WIFSIGNALED(st) ? "killed by signal " + std::to_string(WTERMSIG(st)) : "exit " + std::to_string(rc)) + ": " +
                                last_outcome_line(r.folder + ".log");
        db.infra_failure(r.key, why, attempts);
        progress(r, "INFRASTRUCTURE FAILURE (" + why + ")");
      }
      it = children.erase(it);
    }
  }
  ::sigprocmask(SIG_SETMASK, &old, nullptr);
  const auto k = db.counts();
  const double el = now_s() - t0;
  std::printf("campaign %s: %zu/%zu done, %zu succeeded, %zu infrastructure failure(s), %zu pending; %s wall, %.1f episodes/min\n",
              c.name.c_str(), k.done, k.total, k.successes, k.infra_failed, k.pending, hms(el).c_str(),
              finished_here && el > 0 ? 60.0 * finished_here / el : 0.0);
  if (config_error) return 64;
  if (stopping || g_stop) {
    std::printf("campaign: stopped; `spacemind campaign run %s --resume` continues\n", c.file.c_str());
    return 130;
  }
  return k.infra_failed ? 2 : 0;
}

int cmd_run(const std::string& target, const std::multimap<std::string, std::string>& o, const std::string& self_exe) {
  const std::string file = campaign::resolve(target);
  auto known = campaign::Known::shipped();
  std::string err;
  auto c = campaign::load(file, known, &err);
  if (!c) {
    std::fprintf(stderr, "spacemind campaign: %s", err.c_str());
    return 64;
  }
  const std::string deployment = paths::deployment_dir() + "/" + c->deployment;
  std::error_code ec;
  if (!fs::exists(deployment, ec)) {
    std::fprintf(stderr, "spacemind campaign: %s needs the deployment %s, which this installation does not have\n", c->name.c_str(), deployment.c_str());
    return 2;
  }
  if (c->needs_evolution) {
    std::fprintf(stderr, "spacemind campaign: %s needs the self-evolution component (a shared learned-skill workspace), not built yet\n", c->name.c_str());
    return 2;
  }
  {  // every arg the file sets must be one the deployment declares
    auto d = load_deployment(deployment, Registry::instance());
    if (d.deployment) {
      for (const auto& a : d.deployment->args) known.args.push_back(a.name);
      c = campaign::load(file, known, &err);
      if (!c) {
        std::fprintf(stderr, "spacemind campaign: %s", err.c_str());
        return 64;
      }
    }
  }
  const std::string executor = opt(o, "executor", "local");
  if (executor != "local") {
    std::fprintf(stderr, "spacemind campaign: executor '%s' is not available (local)\n", executor.c_str());
    return 64;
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
  // episodes a killed runner left 'running': imported if they finished, else run again
  for (const auto& r : db.running()) {
    // its processes may still be shutting down (they hold the episode's domain until they are gone)
    if (r.domain >= 0 && !campaign::DomainLease::wait_free(r.domain, 60)) {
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
  sa.sa_handler = [](int) { g_stop = 1; };
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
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
  if (pos.size() != 2 || (action != "run" && action != "status" && action != "report")) {
    std::fprintf(stderr,
                 "usage: spacemind campaign list\n"
                 "       spacemind campaign run NAME|FILE [--jobs N] [--executor local] [--resume] [--out DIR] [--retries N]\n"
                 "                                        [--model ALIAS] [--vlm-url URL] [--model-id ID] [--limit N]\n"
                 "       spacemind campaign status NAME|DIR [--out DIR]\n"
                 "       spacemind campaign report NAME|DIR [--out DIR]\n");
    return 64;
  }
  if (action == "run") return cmd_run(pos[1], o, self_exe);
  if (action == "status") return cmd_status(pos[1], o);
  return cmd_report(pos[1], o);
}

}  // namespace sm::cli
