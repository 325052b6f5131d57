// `spacemind campaign`: the paper's experiments as declarative campaign files (campaigns/*.yaml),
// run episode by episode into one SQLite database, then reported as the paper's tables.
//
// Each episode is a `spacemind run` child with its own DDS domain (a lease from the machine-wide
// allocator, handed to the child so that it stays taken until the whole deployment is gone), its
// own loopback ports (the launcher picks free ones) and its own folder. The runner holds
// <out>/runner.lock, so one runner works a database at a time; a runner killed with -9 takes its
// episodes with it (they get SIGTERM as their parent dies), and `--resume` imports any that still
// finished, runs the rest and never repeats a finished one. The parts are listed in campaign_run.hpp.
#include "campaign_cmd.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>

#include "campaign_run.hpp"
#include "deployment.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/domain/domain_lease.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/paths.hpp"

namespace sm::cli {

namespace campaign_run {
namespace {

int run_campaign(const std::string& target, const Parsed& o, const std::string& self_exe) {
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
    std::fprintf(stderr, "spacemind campaign: %s needs the deployment %s, which this installation does not have\n", c->name.c_str(),
                 deployment.c_str());
    return 2;
  }
  std::map<std::string, std::string> arg_defaults;
  {  // every arg the file sets must be one the deployment declares
    auto d = load_deployment(deployment, Registry::instance());
    if (d.deployment) {
      for (const auto& a : d.deployment->args) known.args.push_back(a.name), arg_defaults[a.name] = a.value;
      c = campaign::load(file, known, &err);
      if (!c) {
        std::fprintf(stderr, "spacemind campaign: %s", err.c_str());
        return sm::exit_code::kUsage;
      }
    }
  }
  // --set ARG=VALUE: one deployment arg for every episode (e.g. protocol=paper); part of each
  // episode's args, so a database run without it refuses to --resume with it
  auto sets = o.options.equal_range("set");
  for (auto it = sets.first; it != sets.second; ++it) {
    const auto eq = it->second.find('=');
    const std::string k = it->second.substr(0, eq);
    if (eq == std::string::npos || std::find(known.args.begin(), known.args.end(), k) == known.args.end()) {
      std::fprintf(stderr, "spacemind campaign: --set %s: write ARG=VALUE with an <arg> of %s\n", it->second.c_str(),
                   c->deployment.c_str());
      return sm::exit_code::kUsage;
    }
    for (auto& e : c->episodes) e.args[k] = it->second.substr(eq + 1);
  }
  // the paper's motion envelope flies on a simulator only (control refuses it elsewhere): say so once
  for (const auto& e : c->episodes) {
    auto arg = [&](const std::string& k) { return e.args.count(k) ? e.args.at(k) : arg_defaults[k]; };
    if (arg("protocol") == "paper" && arg("backend_simulated") != "true") {
      std::fprintf(stderr,
                   "spacemind campaign: %s: protocol=paper flies the reference's motion envelope, which %s refuses on a backend not "
                   "marked as a simulator (backend_simulated=%s); set backend_simulated=true for a simulator, or use protocol=spacemind\n",
                   e.key.c_str(), c->deployment.c_str(), arg("backend_simulated").c_str());
      return sm::exit_code::kUsage;
    }
  }
  const std::string executor = o.get("executor", "local");  // local|slurm: checked when parsed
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
  if (existed && before.total > 0 && !o.has("resume")) {
    std::fprintf(stderr,
                 "spacemind campaign: %s already holds %zu episode(s) of this campaign; --resume continues it, or choose another --out\n",
                 out.db.c_str(), before.total);
    return 1;
  }
  if (const std::string why = db.register_campaign(*c, provenance(o)); !why.empty()) {
    std::fprintf(stderr, "spacemind campaign: %s: %s\n", out.db.c_str(), why.c_str());
    return 1;
  }
  // episodes a killed runner left 'running': imported if they finished, else run again (unless a
  // Slurm array of this campaign is still in the queue: its tasks are running them)
  const bool attached = executor == "slurm" && !slurm_find_job(out.dir / "slurm").empty();
  for (const auto& r : attached ? std::vector<Row>{} : db.running()) {
    // its processes may still be shutting down (they hold the episode's domain until they are gone)
    if (r.domain >= 0 && !domain::DomainLease::wait_free(r.domain, 60)) {
      std::fprintf(stderr, "spacemind campaign: %s is still running (its domain %d is held); try again when it has stopped\n",
                   r.key.c_str(), r.domain);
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

}  // namespace
}  // namespace campaign_run

int cmd_campaign(const std::vector<std::string>& pos, const Parsed& o, const std::string& self_exe) {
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
    std::fprintf(stderr, "spacemind campaign: %s\n",
                 action.empty()    ? "say what to do"
                 : pos.size() != 2 ? ("'" + action + "' needs one NAME, FILE or DIR").c_str()
                                   : ("no action '" + action + "'").c_str());
    return sm::exit_code::kUsage;  // main prints the usage, generated from the subcommand table
  }
  if (action == "run") return campaign_run::run_campaign(pos[1], o, self_exe);
  if (action == "worker") return campaign_run::cmd_worker(pos[1], o, self_exe);
  if (action == "status") return campaign_run::cmd_status(pos[1], o);
  return campaign_run::cmd_report(pos[1], o);
}

}  // namespace sm::cli
