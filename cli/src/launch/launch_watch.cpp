// The launcher: its children's output, exits and restarts, the events it hears, and the status file.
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

namespace sm::launch_impl {

std::string Launcher::describe_status(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  return "status " + std::to_string(status);
}

void Launcher::on_event(const ::sm::Event& e) {
  if (e.id() != "component_silent" && e.id() != "component_missing") return;
  std::lock_guard<std::mutex> l(mu_);
  silent_reports_.push_back(e);
  on_signal(0);  // wake the loop
}

void Launcher::pump_output(int timeout_ms) {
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
  outputs_.erase(std::remove_if(outputs_.begin(), outputs_.end(), [](const Output& o) { return o.fd < 0; }), outputs_.end());
}

void Launcher::emit_line(const std::string& line) {
  ssize_t ignored = ::write(STDOUT_FILENO, line.data(), line.size());
  (void)ignored;
}

Child* Launcher::find_by_pid(pid_t pid) {
  for (auto& c : processes_)
    if (c.pid == pid) return &c;
  for (auto& c : services_)
    if (c.pid == pid) return &c;
  return nullptr;
}

bool Launcher::reap(int* rc) {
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
      log_.warn("process " + c->name + " failed (" + describe_status(status) + "); restarting (" + std::to_string(c->restarts) + "/" +
                std::to_string(p.max_restarts) + ")");
      exited(*c, status, "restarting");
      child_status(*c).restarts = c->restarts;
      publish_status();
      continue;
    }
    c->finished = true;
    std::string why = p.restart == RestartPolicy::Never ? "restart policy is never" : "restart limit reached";
    exited(*c, status, "failed");
    if (p.required) {
      log_.error("required process " + c->name + " failed (" + describe_status(status) + "), " + why + "; stopping the deployment");
      end({"process_failed", c->name, describe_status(status), why});
      *rc = 1;
      must_stop = true;
    } else {
      log_.warn("optional process " + c->name + " failed (" + describe_status(status) + "), " + why);
    }
  }
  return must_stop;
}

LaunchChildStatus& Launcher::child_status(const Child& c) {
  const std::string kind = c.service ? "service" : "process";
  for (auto& s : status_.children)
    if (s.name == c.name && s.kind == kind) return s;
  LaunchChildStatus s;
  s.name = c.name, s.kind = kind, s.state = "starting";
  s.required = c.service || (c.decl && c.decl->required);
  status_.children.push_back(s);
  return status_.children.back();
}

void Launcher::exited(const Child& c, int status, const char* state) {
  auto& s = child_status(c);
  ++s.exits;
  s.last_exit = describe_status(status);
  s.state = state;
  publish_status();
}

void Launcher::end(LaunchEnd e, const char* state) {
  if (!status_.ended_by) status_.ended_by = std::move(e);
  if (state) status_.state = state;
  publish_status();
}

void Launcher::publish_status() {
  if (opt_.status_file.empty()) return;
  std::string err;
  if (!write_launch_status(opt_.status_file, status_, &err) && !status_warned_) {
    log_.warn("cannot write the status file: " + err);
    status_warned_ = true;
  }
}

}  // namespace sm::launch_impl
