// The launcher: starting services (ports, readiness) and processes (argv, environment, participant ids).
#include "launcher_impl.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>

#include "deployment.hpp"
#include "launch_status.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/logger.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/shm.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/redis/client.hpp"

extern char** environ;

namespace sm::launch_impl {

std::vector<std::string> Launcher::base_env(const std::map<std::string, std::string>& extra, const std::string& role) {
  std::map<std::string, std::string> env;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    auto eq = kv.find('=');
    if (eq != std::string::npos) env[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  for (const auto& kv : d_.env) env[kv.first] = kv.second;
  for (const auto& kv : extra) env[kv.first] = kv.second;
  env["FASTRTPS_DEFAULT_PROFILES_FILE"] = transport_.fastdds_profile;
  env["CYCLONEDDS_URI"] = transport_.cyclonedds_uri;
  env["SPACEMIND_DOMAIN_ID"] = std::to_string(d_.domain_id);
  // DDS Security: the deployment's PKI folder and this child's identity (security="none": open, even
  // where the environment names a folder)
  if (d_.security == "none") {
    env.erase("SPACEMIND_SECURITY_DIR");
    env.erase("SPACEMIND_SECURITY_ROLE");
  } else if (!d_.security.empty()) {
    env["SPACEMIND_SECURITY_DIR"] = d_.security;
    env["SPACEMIND_SECURITY_ROLE"] = role;
  }
  std::vector<std::string> out;
  for (const auto& kv : env) out.push_back(kv.first + "=" + kv.second);
  return out;
}

bool Launcher::spawn(Child& c) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return false;
  std::vector<std::string> args = c.argv;
  if (!c.service) {
    // A fresh RTPS participant id per process start (see bus::ParticipantOptions::participant_id).
    args.push_back("--participant-id");
    args.push_back(std::to_string(kFirstProcessParticipantId + next_participant_slot_));
    next_participant_slot_ = (next_participant_slot_ + 1) % kProcessParticipantSlots;
  }
  std::vector<char*> argv, envp;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (auto& e : c.env) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t launcher_pid = ::getpid();
  pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    log_.error("fork failed for " + c.name + ": " + std::strerror(errno));
    return false;
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != launcher_pid) ::_exit(127);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    signal(SIGPIPE, SIG_DFL);
    ::dup2(fds[1], STDOUT_FILENO);
    ::dup2(fds[1], STDERR_FILENO);
    int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    ::execve(argv[0], argv.data(), envp.data());
    const char msg[] = "exec failed\n";
    ssize_t ignored = ::write(STDERR_FILENO, msg, sizeof msg - 1);
    (void)ignored;
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  ::close(fds[1]);
  ::fcntl(fds[0], F_SETFL, O_NONBLOCK);
  outputs_.push_back(Output{"[" + c.name + "] ", fds[0], {}});
  c.pid = pid;
  c.started_at = Clock::now();
  c.restart_pending = false;
  child_status(c).pid = pid, child_status(c).state = "running";
  publish_status();
  log_.info("started " + std::string(c.service ? "service " : "process ") + c.name + " (pid " + std::to_string(pid) + "): " + c.argv[0]);
  return true;
}

std::string Launcher::find_program(const std::string& prog) {
  if (prog.find('/') != std::string::npos) return prog;
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin";
  std::size_t i = 0;
  while (i <= p.size()) {
    auto j = p.find(':', i);
    if (j == std::string::npos) j = p.size();
    std::string cand = p.substr(i, j - i) + "/" + prog;
    if (::access(cand.c_str(), X_OK) == 0) return cand;
    i = j + 1;
  }
  return {};
}

bool Launcher::start_services() {
  for (const auto& s : d_.services) {
    if (!local(s.host)) continue;  // another host's launcher starts it
    int port = s.auto_port ? free_loopback_port() : s.port;
    if (port <= 0) {
      log_.error("no free loopback port for service " + s.name);
      start_failure_ = {s.name, "no free loopback port"};
      return false;
    }
    ports_[s.name] = port;
    Child c;
    c.name = s.name;
    c.service = true;
    c.sdecl = &s;
    if (s.type == "redis-server") {
      std::string prog = find_program("redis-server");
      if (prog.empty()) {
        log_.error("redis-server not found on PATH (scripts/install-deps.sh installs it)");
        start_failure_ = {s.name, "redis-server not found on PATH"};
        return false;
      }
      // a password never on the command line: requirepass in a file of the launcher's private run folder
      std::string perr;
      auto password = redis::read_password(s.password_file, s.password_env, &perr);
      if (!password) {
        log_.error("service " + s.name + ": " + perr);
        start_failure_ = {s.name, perr};
        return false;
      }
      c.argv = {prog};
      if (!password->empty() && run_dir_.empty()) {
        log_.error("service " + s.name + ": no private run folder for its password file");
        start_failure_ = {s.name, "no private run folder for its password file"};
        return false;
      }
      if (!password->empty()) {
        std::string quoted;
        for (char ch : *password) quoted += (ch == '"' || ch == '\\') ? std::string("\\") + ch : std::string(1, ch);
        const std::string conf = run_dir_ + "/" + s.name + ".conf";
        if (!files::write_atomic(conf, "requirepass \"" + quoted + "\"\n", &perr)) {
          log_.error("service " + s.name + ": cannot write its configuration: " + perr);
          start_failure_ = {s.name, "cannot write its configuration: " + perr};
          return false;
        }
        c.argv.push_back(conf);
        service_passwords_[s.name] = *password;
      }
      // on a deployment with hosts, also the host's own address (the other hosts reach it there)
      std::vector<std::string> bind = {"127.0.0.1"};
      if (const HostDecl* h = d_.host(s.host); h && h->address != "127.0.0.1") bind.push_back(h->address);
      c.argv.push_back("--bind");
      c.argv.insert(c.argv.end(), bind.begin(), bind.end());
      for (const std::string& a :
           {std::string("--port"), std::to_string(port), std::string("--save"), std::string(""), std::string("--appendonly"),
            std::string("no"), std::string("--daemonize"), std::string("no"), std::string("--protected-mode"), std::string("yes"),
            std::string("--dir"), run_dir_.empty() ? std::string("/tmp") : run_dir_})
        c.argv.push_back(a);
    } else {
      std::map<std::string, std::string> vars = service_vars(d_, ports_, bin_dir(), opt_.host);
      vars["port"] = std::to_string(port);
      for (const auto& w : s.command) {
        std::string unknown;
        auto t = substitute(w, vars, &unknown);
        if (!t) {
          log_.error("service " + s.name + ": unknown variable '" + unknown + "' in command");
          start_failure_ = {s.name, "unknown variable '" + unknown + "' in its command"};
          return false;
        }
        c.argv.push_back(*t);
      }
      std::string prog = find_program(c.argv[0]);
      if (prog.empty()) {
        log_.error("service " + s.name + ": program '" + c.argv[0] + "' not found");
        start_failure_ = {s.name, "program '" + c.argv[0] + "' not found"};
        return false;
      }
      c.argv[0] = prog;
    }
    c.env = base_env({}, "ground");  // a service that joins the bus is the ground's (the console, the recorder)
    services_.push_back(std::move(c));
    Child& started = services_.back();
    if (!spawn(started)) {
      start_failure_ = {s.name, "could not be started"};
      return false;
    }
    if (!wait_ready(started, port)) return false;
    log_.info("service " + s.name + " ready on 127.0.0.1:" + std::to_string(port));
  }
  return true;
}

bool Launcher::wait_ready(Child& c, int port) {
  if (c.sdecl->type == "exec" && c.sdecl->ready == "none") return true;
  bool redis = c.sdecl->type == "redis-server";
  auto deadline = Clock::now() + std::chrono::seconds(15);
  while (Clock::now() < deadline) {
    pump_output(50);
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.pid = -1;
      pump_output(0);
      log_.error("service " + c.name + " exited during start-up (" + describe_status(status) + ")");
      exited(c, status, "failed");
      start_failure_ = {c.name, "exited during start-up (" + describe_status(status) + ")"};
      return false;
    }
    auto pw = service_passwords_.find(c.name);
    if (probe_port(port, redis, pw == service_passwords_.end() ? std::string() : pw->second)) return true;
  }
  log_.error("service " + c.name + " not ready on port " + std::to_string(port) + " after 15 s");
  start_failure_ = {c.name, "not ready on port " + std::to_string(port) + " after 15 s"};
  return false;
}

void Launcher::prepare_processes() {
  auto vars = service_vars(d_, ports_, bin_dir(), opt_.host);
  for (const auto& p : d_.processes) {
    if (!local(p.host)) continue;  // another host's launcher starts it
    Child c;
    c.name = p.name;
    c.decl = &p;
    c.argv = {opt_.self_exe,  "container",
              "--deployment", opt_.deployment_file,
              "--process",    p.name,
              "--domain",     std::to_string(d_.domain_id),
              "--profile",    transport_.fastdds_profile};
    for (const auto& kv : vars) {
      c.argv.push_back("--var");
      c.argv.push_back(kv.first + "=" + kv.second);
    }
    c.env = base_env(p.env, p.name);
    processes_.push_back(std::move(c));
  }
  missing_grace_s_ = health_param_s(d_, vars, "startup_grace_s");
  silent_after_s_ = health_param_s(d_, vars, "timeout_s");
}

// The longest value of a health monitor's param (the registry's default where one does not set it):
// startup_grace_s (an instance that young is left alone when health reports it missing), timeout_s
// (a component this host heard more recently than that is not hung).
double Launcher::health_param_s(const Deployment& d, const std::map<std::string, std::string>& vars, const std::string& param) {
  const auto* entry = Registry::instance().find("health.Monitor");
  double grace = 0;
  for (const auto& p : d.processes)
    for (const auto& comp : p.components) {
      if (comp.type != "health.Monitor") continue;
      std::string text;
      if (auto it = comp.params.find(param); it != comp.params.end()) {
        std::string unknown;
        text = substitute(it->second, vars, &unknown).value_or("");
      } else if (entry) {
        for (const auto& spec : entry->info.params)
          if (spec.name == param && spec.default_text) text = *spec.default_text;
      }
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (!text.empty() && end && *end == '\0') grace = std::max(grace, v);
    }
  return grace;
}

}  // namespace sm::launch_impl
