#include "launcher.hpp"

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
    if (error)
      *error = "transport profile not found: " + t.fastdds_profile + " (SPACEMIND_HOME names the folder holding deployment/profiles)";
    return std::nullopt;
  }
  return t;
}

namespace launch_impl {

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
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

// One TCP probe; with ping, also requires a Redis "+PONG" (after AUTH when there is a password).
bool probe_port(int port, bool redis_ping, const std::string& password) {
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
    std::string req = "PING\r\n";
    if (!password.empty())  // RESP, so that no character of the password needs quoting
      req = "*2\r\n$4\r\nAUTH\r\n$" + std::to_string(password.size()) + "\r\n" + password + "\r\n" + req;
    ok = ::send(fd, req.data(), req.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(req.size());
    std::string got;
    char buf[64];
    const std::string want = password.empty() ? "+PONG" : "+OK\r\n+PONG";
    while (ok && got.size() < want.size()) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      got.append(buf, static_cast<std::size_t>(n));
    }
    ok = ok && got.compare(0, want.size(), want) == 0;
  }
  ::close(fd);
  return ok;
}

int Launcher::run() {
  auto loaded = load_deployment(opt_.deployment_file, Registry::instance(), opt_.args);
  if (loaded.ok())
    for (auto& e : check_security(*loaded.deployment)) loaded.errors.push_back(std::move(e));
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
  if (!select_host(&err)) {
    log_.error(err);
    end({"invalid", "", err, ""}, "stopped");
    return exit_code::kInvalid;
  }
  install_signals();
  run_dir_ = make_run_dir();
  if (!write_host_profiles(&err)) {
    log_.error("cannot write the transport profiles for host " + opt_.host + ": " + err);
    end({"start_failed", "", err, ""}, "stopped");
    shutdown();
    return exit_code::kFailed;
  }
  check_peers();

  int rc = 0;
  publish_status();
  if (!start_services()) rc = 1, end({"start_failed", start_failure_.first, start_failure_.second, ""});
  if (rc == 0) {
    if (d_.security == "none") {
      ::unsetenv("SPACEMIND_SECURITY_DIR");
    } else if (!d_.security.empty()) {
      ::setenv("SPACEMIND_SECURITY_DIR", d_.security.c_str(), 1);
      ::setenv("SPACEMIND_SECURITY_ROLE", "launcher", 1);
      log_.info("DDS Security on: PKI folder " + d_.security + " (each process joins with its own identity)");
    }
    try {
      participant_ = std::make_unique<bus::Participant>(bus::ParticipantOptions{d_.domain_id, "launcher", transport_.fastdds_profile});
      // what this host hears of its own components: a silence health reports from across a broken
      // link is checked against it before a process is killed
      heartbeats_ = std::make_unique<bus::Reader<::sm::Heartbeat>>(*participant_, topics::kHeartbeat, bus::QosPreset::Telemetry,
                                                                   [this](const ::sm::Heartbeat& hb) {
                                                                     std::lock_guard<std::mutex> l(mu_);
                                                                     heard_[hb.header().source()] = {hb.pid(), Clock::now()};
                                                                   });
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
    log_.info("deployment '" + d_.name + "' up" + (opt_.host.empty() ? "" : " on host " + opt_.host) + ": " +
              std::to_string(processes_.size()) + " process(es), " + std::to_string(services_.size()) + " service(s), domain " +
              std::to_string(d_.domain_id));
    status_.state = "running";
    publish_status();
    rc = supervise();
  }
  shutdown();
  return rc;
}

void Launcher::install_signals() {
  if (::pipe2(g_signal_pipe, O_CLOEXEC | O_NONBLOCK) != 0) throw std::runtime_error("pipe2 failed");
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGCHLD, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

std::string Launcher::make_run_dir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / ("spacemind-" + d_.name + "-XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (!mkdtemp(buf.data())) return {};
  return buf.data();
}

int Launcher::supervise() {
  int rc = 0;
  auto end =
      opt_.duration_s > 0 ? Clock::now() + std::chrono::milliseconds(static_cast<long>(opt_.duration_s * 1000)) : Clock::time_point::max();
  for (;;) {
    pump_output(100);
    if (stop_signal_) {
      log_.info(std::string("received ") + (stop_signal_ == SIGINT ? "SIGINT" : "SIGTERM") + "; stopping");
      this->end({"signal", "", stop_signal_ == SIGINT ? "SIGINT" : "SIGTERM", ""});
      return rc;
    }
    if (reap(&rc)) return rc;  // waitpid(WNOHANG) every tick: SIGCHLD only wakes the loop
    handle_silent_reports();
    if (!status_.peers.empty() && Clock::now() - last_peer_check_ > std::chrono::seconds(5)) check_peers();
    for (auto& c : processes_) {
      if (!c.restart_pending || Clock::now() < c.restart_at) continue;
      if (!spawn(c)) {
        c.restart_pending = false;
        c.finished = true;
      }
    }
    // a host of a deployment may run services only (the ground's console): it runs until stopped
    bool all_done = !processes_.empty();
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

void Launcher::terminate(std::vector<Child>& group, const char* what) {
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

void Launcher::shutdown() {
  stopping_ = true;
  status_.state = "stopping";
  publish_status();
  terminate(processes_, "process");
  events_.reset();
  heartbeats_.reset();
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

void Launcher::handle_silent_reports() {
  std::deque<::sm::Event> reports;
  {
    std::lock_guard<std::mutex> l(mu_);
    reports.swap(silent_reports_);
  }
  for (const auto& e : reports) {
    Child* c = reported_process(e);
    if (!c) continue;
    const bool missing = e.id() == "component_missing";
    if (missing) {
      log_.warn("health has never heard " + e.subject() + " of process " + c->name + " (pid " + std::to_string(c->pid) + ", up " +
                std::to_string(static_cast<int>(std::chrono::duration<double>(Clock::now() - c->started_at).count())) +
                " s); killing it so the restart policy applies");
    } else {
      log_.warn("health reports " + e.subject() + " silent in process " + c->name + " (pid " + std::to_string(c->pid) +
                "); killing it so the restart policy applies");
    }
    child_status(*c).killed_for = (missing ? "never heard: " : "silent: ") + e.subject();
    ::kill(-c->pid, SIGKILL);
  }
}

Child* Launcher::reported_process(const ::sm::Event& e) {
  for (auto& c : processes_) {
    if (c.pid <= 0 || c.finished) continue;
    if (e.id() == "component_silent") {
      if (c.name != e.process()) continue;
      if (e.subject_pid() != 0 && e.subject_pid() != c.pid) continue;  // about an instance already gone
      // heard here, by this pid, within health's silence timeout: the link to health broke, not the process
      std::pair<long, Clock::time_point> last{0, {}};
      {
        std::lock_guard<std::mutex> l(mu_);
        if (auto it = heard_.find(e.subject()); it != heard_.end()) last = it->second;
      }
      const double ago = std::chrono::duration<double>(Clock::now() - last.second).count();
      if (last.first == c.pid && ago < silent_after_s_) {
        log_.warn("health reports " + e.subject() + " silent, but this host heard it " + std::to_string(ago).substr(0, 4) +
                  " s ago: a broken link to health, not a hung process; left running");
        return nullptr;
      }
      return &c;
    }
    // component_missing: the local process that holds the component (on another host: that host's
    // launcher acts), and only an instance older than health's grace (a fresh restart gets its own)
    bool holds = false;
    for (const auto& comp : c.decl->components) holds = holds || comp.name == e.subject();
    if (!holds) continue;
    if (std::chrono::duration<double>(Clock::now() - c.started_at).count() < missing_grace_s_) return nullptr;
    return &c;
  }
  return nullptr;
}

}  // namespace launch_impl

int launch(const LaunchOptions& options) { return launch_impl::Launcher(options).run(); }

}  // namespace sm
