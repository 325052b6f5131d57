#include "launcher.hpp"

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

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>

#include "deployment.hpp"
#include "launch_status.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/logger.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/shm.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/paths.hpp"

extern char** environ;

namespace sm {


std::optional<TransportFiles> resolve_transport(const std::string& transport, std::string* error) {
  namespace fs = std::filesystem;
  TransportFiles t;
  std::string dir = paths::profiles_dir();
  if (transport == "loopback" || transport == "tuned") {
    t.fastdds_profile = dir + "/fastdds_" + transport + ".xml";
    t.cyclonedds_uri = "file://" + dir + "/cyclonedds_" + transport + ".xml";
  } else {
    t.fastdds_profile = transport;
    t.cyclonedds_uri = "file://" + dir + "/cyclonedds_loopback.xml";
  }
  if (!fs::exists(t.fastdds_profile)) {
    if (error) *error = "transport profile not found: " + t.fastdds_profile + " (SPACEMIND_HOME names the folder holding deployment/profiles)";
    return std::nullopt;
  }
  return t;
}

namespace {

using Clock = std::chrono::steady_clock;

int g_signal_pipe[2] = {-1, -1};

void on_signal(int sig) {
  int saved = errno;
  unsigned char b = static_cast<unsigned char>(sig);
  ssize_t ignored = ::write(g_signal_pipe[1], &b, 1);
  (void)ignored;
  errno = saved;
}

int free_loopback_port() {
  int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  int port = -1;
  socklen_t len = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

// One TCP probe; with ping, also requires a Redis "+PONG".
bool probe_port(int port, bool redis_ping) {
  int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  timeval tv{0, 300000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  if (ok && redis_ping) {
    const char ping[] = "PING\r\n";
    ok = ::send(fd, ping, sizeof ping - 1, MSG_NOSIGNAL) == static_cast<ssize_t>(sizeof ping - 1);
    char buf[16] = {0};
    ok = ok && ::recv(fd, buf, sizeof buf - 1, 0) >= 5 && std::strncmp(buf, "+PONG", 5) == 0;
  }
  ::close(fd);
  return ok;
}

struct Child {
  std::string name;
  bool service = false;
  const ProcessDecl* decl = nullptr;
  const ServiceDecl* sdecl = nullptr;
  std::vector<std::string> argv;
  std::vector<std::string> env;
  pid_t pid = -1;
  int restarts = 0;
  bool finished = false;  // exited and will not be restarted
  bool restart_pending = false;
  Clock::time_point restart_at;
  Clock::time_point started_at;
};

struct Output {
  std::string prefix;
  int fd;
  std::string buffer;
};

class Launcher {
 public:
  explicit Launcher(const LaunchOptions& o) : opt_(o), log_("launcher") {}

  int run() {
    auto loaded = load_deployment(opt_.deployment_file, Registry::instance(), opt_.args);
    status_.launcher_pid = static_cast<long>(::getpid());
    status_.deployment = std::filesystem::path(opt_.deployment_file).stem().string();
    if (!loaded.ok()) {
      std::fputs(loaded.report().c_str(), stderr);
      std::fprintf(stderr, "%s: %zu error(s); nothing was started\n", opt_.deployment_file.c_str(), loaded.errors.size());
      end({"invalid", "", std::to_string(loaded.errors.size()) + " error(s) in " + opt_.deployment_file, ""}, "stopped");
      return exit_code::kInvalid;
    }
    d_ = *loaded.deployment;
    status_.deployment = d_.name;
    if (opt_.domain_override) d_.domain_id = *opt_.domain_override;
    if (opt_.transport_override) d_.transport = *opt_.transport_override;
    std::string err;
    auto transport = resolve_transport(d_.transport, &err);
    if (!transport) {
      log_.error(err);
      end({"invalid", "", err, ""}, "stopped");
      return exit_code::kInvalid;
    }
    transport_ = *transport;
    install_signals();
    run_dir_ = make_run_dir();

    int rc = 0;
    publish_status();
    if (!start_services()) rc = 1, end({"start_failed", start_failure_.first, start_failure_.second, ""});
    if (rc == 0) {
      try {
        participant_ = std::make_unique<bus::Participant>(
            bus::ParticipantOptions{d_.domain_id, "launcher", transport_.fastdds_profile});
        events_ = std::make_unique<bus::Reader<::sm::Event>>(*participant_, topics::kEvent, bus::QosPreset::Telemetry,
                                                             [this](const ::sm::Event& e) { on_event(e); });
      } catch (const std::exception& e) {
        log_.error(std::string("cannot join the bus: ") + e.what());
        rc = 1;
        end({"start_failed", "", std::string("cannot join the bus: ") + e.what(), ""});
      }
    }
    if (rc == 0) {
      prepare_processes();
      for (auto& c : processes_) spawn(c);
      log_.info("deployment '" + d_.name + "' up: " + std::to_string(processes_.size()) + " process(es), " +
                std::to_string(services_.size()) + " service(s), domain " + std::to_string(d_.domain_id));
      status_.state = "running";
      publish_status();
      rc = supervise();
    }
    shutdown();
    return rc;
  }

 private:
  void install_signals() {
    if (::pipe2(g_signal_pipe, O_CLOEXEC | O_NONBLOCK) != 0) throw std::runtime_error("pipe2 failed");
    struct sigaction sa{};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGCHLD, &sa, nullptr);
    signal(SIGPIPE, SIG_IGN);
  }

  std::string make_run_dir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / ("spacemind-" + d_.name + "-XXXXXX")).string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (!mkdtemp(buf.data())) return {};
    return buf.data();
  }

  std::vector<std::string> base_env(const std::map<std::string, std::string>& extra) {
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
    std::vector<std::string> out;
    for (const auto& kv : env) out.push_back(kv.first + "=" + kv.second);
    return out;
  }

  // fork + exec with stdout/stderr into a pipe whose lines we forward. Only async-signal-safe calls
  // happen in the child.
  bool spawn(Child& c) {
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

  std::string bin_dir() const { return std::filesystem::path(opt_.self_exe).parent_path().string(); }

  std::string find_program(const std::string& prog) {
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

  bool start_services() {
    for (const auto& s : d_.services) {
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
        c.argv = {prog, "--bind", "127.0.0.1", "--port", std::to_string(port), "--save", "", "--appendonly", "no",
                  "--daemonize", "no", "--protected-mode", "yes", "--dir", run_dir_.empty() ? "/tmp" : run_dir_};
      } else {
        std::map<std::string, std::string> vars = service_vars(d_, ports_, bin_dir());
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
      c.env = base_env({});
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

  bool wait_ready(Child& c, int port) {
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
      if (probe_port(port, redis)) return true;
    }
    log_.error("service " + c.name + " not ready on port " + std::to_string(port) + " after 15 s");
    start_failure_ = {c.name, "not ready on port " + std::to_string(port) + " after 15 s"};
    return false;
  }

  void prepare_processes() {
    auto vars = service_vars(d_, ports_, bin_dir());
    for (const auto& p : d_.processes) {
      Child c;
      c.name = p.name;
      c.decl = &p;
      c.argv = {opt_.self_exe, "container", "--deployment", opt_.deployment_file, "--process", p.name, "--domain",
                std::to_string(d_.domain_id), "--profile", transport_.fastdds_profile};
      for (const auto& kv : vars) {
        c.argv.push_back("--var");
        c.argv.push_back(kv.first + "=" + kv.second);
      }
      c.env = base_env(p.env);
      processes_.push_back(std::move(c));
    }
  }

  static std::string describe_status(int status) {
    if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
    if (WIFSIGNALED(status)) return std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
    return "status " + std::to_string(status);
  }

  void on_event(const ::sm::Event& e) {
    if (e.id() != "component_silent") return;
    std::lock_guard<std::mutex> l(mu_);
    silent_reports_.push_back(e);
    on_signal(0);  // wake the loop
  }

  void pump_output(int timeout_ms) {
    std::vector<pollfd> pfds;
    pfds.push_back({g_signal_pipe[0], POLLIN, 0});
    for (auto& o : outputs_) pfds.push_back({o.fd, POLLIN, 0});
    int n = ::poll(pfds.data(), pfds.size(), timeout_ms);
    if (n <= 0) return;
    if (pfds[0].revents & POLLIN) {
      unsigned char buf[64];
      ssize_t r;
      while ((r = ::read(g_signal_pipe[0], buf, sizeof buf)) > 0) {
        for (ssize_t i = 0; i < r; ++i) {
          if (buf[i] == SIGINT || buf[i] == SIGTERM) stop_signal_ = buf[i];
        }
      }
    }
    for (std::size_t i = 1; i < pfds.size(); ++i) {
      if (!(pfds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Output& o = outputs_[i - 1];
      char buf[8192];
      ssize_t r;
      while ((r = ::read(o.fd, buf, sizeof buf)) > 0) o.buffer.append(buf, static_cast<std::size_t>(r));
      std::size_t nl;
      while ((nl = o.buffer.find('\n')) != std::string::npos) {
        emit_line(o.prefix + o.buffer.substr(0, nl + 1));
        o.buffer.erase(0, nl + 1);
      }
      if (r == 0) {  // EOF: the writer side is gone
        if (!o.buffer.empty()) emit_line(o.prefix + o.buffer + "\n");
        ::close(o.fd);
        o.fd = -1;
      }
    }
    outputs_.erase(std::remove_if(outputs_.begin(), outputs_.end(), [](const Output& o) { return o.fd < 0; }),
                   outputs_.end());
  }

  static void emit_line(const std::string& line) {
    ssize_t ignored = ::write(STDOUT_FILENO, line.data(), line.size());
    (void)ignored;
  }

  Child* find_by_pid(pid_t pid) {
    for (auto& c : processes_)
      if (c.pid == pid) return &c;
    for (auto& c : services_)
      if (c.pid == pid) return &c;
    return nullptr;
  }

  // Returns true when the deployment must stop, with *rc set.
  bool reap(int* rc) {
    int status = 0;
    pid_t pid;
    bool must_stop = false;
    while ((pid = ::waitpid(-1, &status, WNOHANG)) > 0) {
      Child* c = find_by_pid(pid);
      if (!c) continue;
      c->pid = -1;
      if (stopping_) {
        exited(*c, status, "stopped");
        continue;
      }
      if (c->service) {
        log_.error("service " + c->name + " stopped unexpectedly (" + describe_status(status) + "); stopping the deployment");
        exited(*c, status, "failed");
        end({"service_failed", c->name, describe_status(status), ""});
        *rc = 1;
        must_stop = true;
        continue;
      }
      bool failed = !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
      if (!failed) {
        log_.info("process " + c->name + " exited cleanly");
        exited(*c, status, "exited");
        c->finished = true;
        continue;
      }
      const ProcessDecl& p = *c->decl;
      if (p.restart == RestartPolicy::OnFailure && c->restarts < p.max_restarts) {
        ++c->restarts;
        c->restart_pending = true;
        c->restart_at = Clock::now() + std::chrono::milliseconds(300);
        log_.warn("process " + c->name + " failed (" + describe_status(status) + "); restarting (" +
                  std::to_string(c->restarts) + "/" + std::to_string(p.max_restarts) + ")");
        exited(*c, status, "restarting");
        child_status(*c).restarts = c->restarts;
        publish_status();
        continue;
      }
      c->finished = true;
      std::string why = p.restart == RestartPolicy::Never ? "restart policy is never" : "restart limit reached";
      exited(*c, status, "failed");
      if (p.required) {
        log_.error("required process " + c->name + " failed (" + describe_status(status) + "), " + why +
                   "; stopping the deployment");
        end({"process_failed", c->name, describe_status(status), why});
        *rc = 1;
        must_stop = true;
      } else {
        log_.warn("optional process " + c->name + " failed (" + describe_status(status) + "), " + why);
      }
    }
    return must_stop;
  }

  void handle_silent_reports() {
    std::deque<::sm::Event> reports;
    {
      std::lock_guard<std::mutex> l(mu_);
      reports.swap(silent_reports_);
    }
    for (const auto& e : reports) {
      for (auto& c : processes_) {
        if (c.name != e.process() || c.pid <= 0) continue;
        if (e.subject_pid() != 0 && e.subject_pid() != c.pid) continue;  // about an instance already gone
        log_.warn("health reports " + e.subject() + " silent in process " + c.name + " (pid " + std::to_string(c.pid) +
                  "); killing it so the restart policy applies");
        ::kill(-c.pid, SIGKILL);
      }
    }
  }

  int supervise() {
    int rc = 0;
    auto end = opt_.duration_s > 0 ? Clock::now() + std::chrono::milliseconds(static_cast<long>(opt_.duration_s * 1000))
                                   : Clock::time_point::max();
    for (;;) {
      pump_output(100);
      if (stop_signal_) {
        log_.info(std::string("received ") + (stop_signal_ == SIGINT ? "SIGINT" : "SIGTERM") + "; stopping");
        this->end({"signal", "", stop_signal_ == SIGINT ? "SIGINT" : "SIGTERM", ""});
        return rc;
      }
      if (reap(&rc)) return rc;  // waitpid(WNOHANG) every tick: SIGCHLD only wakes the loop
      handle_silent_reports();
      for (auto& c : processes_) {
        if (!c.restart_pending || Clock::now() < c.restart_at) continue;
        if (!spawn(c)) {
          c.restart_pending = false;
          c.finished = true;
        }
      }
      bool all_done = true;
      for (auto& c : processes_) all_done = all_done && c.finished;
      if (all_done) {
        log_.info("all processes have exited");
        this->end({"all_exited", "", "", ""});
        return rc;
      }
      if (Clock::now() >= end) {
        log_.info("duration elapsed; stopping");
        this->end({"duration", "", "", ""});
        return rc;
      }
    }
  }

  void terminate(std::vector<Child>& group, const char* what) {
    for (auto& c : group)
      if (c.pid > 0) ::kill(-c.pid, SIGTERM);
    auto deadline = Clock::now() + std::chrono::seconds(8);
    for (;;) {
      int dummy = 0;
      reap(&dummy);
      bool alive = false;
      for (auto& c : group) alive = alive || c.pid > 0;
      if (!alive) break;
      if (Clock::now() >= deadline) {
        for (auto& c : group)
          if (c.pid > 0) {
            log_.warn(std::string(what) + " " + c.name + " did not stop in 8 s; killing it");
            ::kill(-c.pid, SIGKILL);
          }
        deadline = Clock::now() + std::chrono::seconds(2);
      }
      pump_output(50);
    }
  }

  void shutdown() {
    stopping_ = true;
    status_.state = "stopping";
    publish_status();
    terminate(processes_, "process");
    events_.reset();
    participant_.reset();
    terminate(services_, "service");
    for (int i = 0; i < 5 && !outputs_.empty(); ++i) pump_output(20);
    int removed = clean_fastdds_shm();
    if (removed > 0) log_.info("removed " + std::to_string(removed) + " stale shared-memory file(s)");
    if (!run_dir_.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(run_dir_, ec);
    }
    status_.state = "stopped";
    publish_status();
    log_.info("stopped");
  }

  // ---------------------------------------------------------------- the status file (launch_status.hpp)
  LaunchChildStatus& child_status(const Child& c) {
    const std::string kind = c.service ? "service" : "process";
    for (auto& s : status_.children)
      if (s.name == c.name && s.kind == kind) return s;
    LaunchChildStatus s;
    s.name = c.name, s.kind = kind, s.state = "starting";
    s.required = c.service || (c.decl && c.decl->required);
    status_.children.push_back(s);
    return status_.children.back();
  }
  void exited(const Child& c, int status, const char* state) {
    auto& s = child_status(c);
    ++s.exits;
    s.last_exit = describe_status(status);
    s.state = state;
    publish_status();
  }
  // The first end is the one that counts (a signal during a failure's shutdown does not replace it).
  void end(LaunchEnd e, const char* state = nullptr) {
    if (!status_.ended_by) status_.ended_by = std::move(e);
    if (state) status_.state = state;
    publish_status();
  }
  void publish_status() {
    if (opt_.status_file.empty()) return;
    std::string err;
    if (!write_launch_status(opt_.status_file, status_, &err) && !status_warned_) {
      log_.warn("cannot write the status file: " + err);
      status_warned_ = true;
    }
  }

  LaunchOptions opt_;
  Logger log_;
  Deployment d_;
  TransportFiles transport_;
  std::string run_dir_;
  std::map<std::string, int> ports_;
  std::vector<Child> services_;
  std::vector<Child> processes_;
  std::vector<Output> outputs_;
  std::unique_ptr<bus::Participant> participant_;
  std::unique_ptr<bus::Reader<::sm::Event>> events_;
  std::mutex mu_;
  std::deque<::sm::Event> silent_reports_;
  // Processes get participant ids 16..63; tools, tests and the launcher itself take the free ids
  // below 16 automatically. The loopback profiles discover ids 0..63.
  static constexpr int kFirstProcessParticipantId = 16;
  static constexpr int kProcessParticipantSlots = 48;
  int next_participant_slot_ = 0;
  int stop_signal_ = 0;
  bool stopping_ = false;
  LaunchStatus status_;
  bool status_warned_ = false;
  std::pair<std::string, std::string> start_failure_;  // the service that did not start, and why
};

}  // namespace

int launch(const LaunchOptions& options) { return Launcher(options).run(); }

}  // namespace sm
