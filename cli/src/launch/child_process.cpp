#include "child_process.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <thread>

namespace sm::cli {

namespace {
[[noreturn]] void exec_or_exit(const std::vector<std::string>& argv) {
  std::vector<char*> a;
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  ::execvp(a[0], a.data());
  std::perror("exec");
  ::_exit(127);
}
}  // namespace

pid_t spawn(const std::vector<std::string>& argv, const SpawnOptions& o) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  if (o.parent_death_signal) ::prctl(PR_SET_PDEATHSIG, o.parent_death_signal);
  if (o.signal_mask) ::sigprocmask(SIG_SETMASK, o.signal_mask, nullptr);
  if (o.own_process_group) ::setpgid(0, 0);
  if (o.keep_fd >= 0) ::fcntl(o.keep_fd, F_SETFD, ::fcntl(o.keep_fd, F_GETFD) & ~FD_CLOEXEC);
  if (!o.log.empty()) {
    const int fd = ::open(o.log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd >= 0) ::dup2(fd, 1), ::dup2(fd, 2);
  }
  const int devnull = ::open("/dev/null", O_RDONLY);
  if (devnull >= 0) ::dup2(devnull, 0);
  exec_or_exit(argv);
}

bool wait_exit(pid_t pid, int* status, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    if (::waitpid(pid, status, WNOHANG) == pid) return true;
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a child's exit: nothing to wait on but polling
  }
}

int stop_child(pid_t pid, double grace_s) {
  int st = 0;
  ::kill(pid, SIGINT);
  if (wait_exit(pid, &st, grace_s)) return st;
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &st, 0);
  return st;
}

std::string capture_stdout(const std::vector<std::string>& argv) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return "";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(p[1], 1);
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) ::dup2(devnull, 2);
    exec_or_exit(argv);
  }
  ::close(p[1]);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::read(p[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  ::close(p[0]);
  int st = 0;
  if (pid < 0 || ::waitpid(pid, &st, 0) != pid || !WIFEXITED(st) || WEXITSTATUS(st) != 0) return "";
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace sm::cli
