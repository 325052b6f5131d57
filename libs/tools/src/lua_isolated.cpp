// run_lua_isolated: one execute_code script in the sm-lua-sandbox process, killed at its wall-clock
// limit wherever it is (inside a C function too), so a script can stall nothing but itself.
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "spacemind/paths.hpp"
#include "spacemind/tools/lua_sandbox.hpp"

namespace sm::tools {

namespace {

constexpr std::size_t kMaxReply = 4u << 20;  // the helper caps its output far below this

struct Fd {
  int fd = -1;
  ~Fd() { reset(); }
  void reset() {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
};

// Writes all of data; a helper that died early gives EPIPE, not a SIGPIPE for the whole process.
bool write_all(int fd, const std::string& data) {
  sigset_t pipe_set, old;
  sigemptyset(&pipe_set);
  sigaddset(&pipe_set, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_set, &old);
  bool ok = true;
  for (std::size_t off = 0; off < data.size();) {
    const ssize_t n = ::write(fd, data.data() + off, data.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ok = false;
      break;
    }
    off += static_cast<std::size_t>(n);
  }
  if (!ok) {  // take the SIGPIPE this thread raised, so it is not delivered once unblocked
    timespec zero{0, 0};
    sigtimedwait(&pipe_set, nullptr, &zero);
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  return ok;
}

}  // namespace

std::string sandbox_helper() {
  namespace fs = std::filesystem;
  std::vector<fs::path> where = {fs::path(paths::program_dir()) / "sm-lua-sandbox",
                                 fs::path(paths::program_dir()) / "../bin/sm-lua-sandbox"};
  try {
    where.push_back(fs::path(paths::home()) / "../../bin/sm-lua-sandbox");
  } catch (const std::exception&) {}
  for (const auto& p : where)
    if (::access(p.c_str(), X_OK) == 0) return fs::weakly_canonical(p).string();
  return "";
}

SandboxResult run_lua_isolated(const std::string& code, const SandboxLimits& limits) {
  SandboxResult r;
  const auto t0 = std::chrono::steady_clock::now();
  auto finish = [&](std::string error) {
    r.ok = false;
    r.error = std::move(error);
    r.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  static const std::string helper = sandbox_helper();
  if (helper.empty())
    return finish("the sandbox program sm-lua-sandbox is missing (looked beside " + paths::program_dir() +
                  " and in the install's bin/); nothing was run");

  int in_pipe[2], out_pipe[2];
  if (::pipe2(in_pipe, O_CLOEXEC) != 0) return finish(std::string("sandbox: pipe: ") + std::strerror(errno));
  Fd in_r{in_pipe[0]}, in_w{in_pipe[1]};
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) return finish(std::string("sandbox: pipe: ") + std::strerror(errno));
  Fd out_r{out_pipe[0]}, out_w{out_pipe[1]};

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, in_r.fd, STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&fa, out_w.fd, STDOUT_FILENO);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  char* argv[] = {const_cast<char*>(helper.c_str()), nullptr};
  char* envp[] = {nullptr};  // the script needs nothing from the environment
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, helper.c_str(), &fa, &attr, argv, envp);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) return finish("sandbox: cannot start " + helper + ": " + std::strerror(rc));
  in_r.reset();
  out_w.reset();

  const nlohmann::json req = {{"code", code},
                              {"instructions", limits.instructions},
                              {"memory_bytes", limits.memory_bytes},
                              {"wall_ms", static_cast<long long>(limits.wall.count())},
                              {"max_output_bytes", limits.max_output_bytes}};
  write_all(in_w.fd, req.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  in_w.reset();

  // The hard limit: the script's own wall-clock limit plus a short grace for start-up, then SIGKILL.
  const auto deadline = t0 + limits.wall + std::chrono::milliseconds(300);
  std::string reply;
  bool killed = false, eof = false;
  while (!eof) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      ::kill(pid, SIGKILL);
      killed = true;
      break;
    }
    pollfd p{out_r.fd, POLLIN, 0};
    const int n = ::poll(&p, 1, static_cast<int>(left));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) continue;
    char buf[65536];
    const ssize_t got = ::read(out_r.fd, buf, sizeof buf);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0)
      eof = true;
    else if (reply.size() < kMaxReply)
      reply.append(buf, static_cast<std::size_t>(got));
  }
  int status = 0;
  pid_t w;
  do w = ::waitpid(pid, &status, 0);
  while (w < 0 && errno == EINTR);
  const bool reaped = w == pid;

  if (killed)
    return finish("wall-clock limit of " + std::to_string(limits.wall.count()) +
                  " ms exceeded (the script's process was stopped; a long pattern match or string operation does not return early)");
  nlohmann::json j = nlohmann::json::parse(reply, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    if (reaped && WIFSIGNALED(status)) {
      const int sig = WTERMSIG(status);
      return finish(sig == SIGXCPU || sig == SIGKILL ? "CPU-time limit exceeded (the script's process was stopped)"
                                                     : std::string("the script's process died (signal ") + strsignal(sig) + ")");
    }
    return finish("the sandbox gave no result (exit status " + std::to_string(reaped && WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                  ")");
  }
  r.ok = j.value("ok", false);
  r.output = j.value("output", "");
  r.value = j.value("value", "");
  r.error = j.value("error", "");
  r.instructions = j.value("instructions", 0LL);
  r.peak_memory = j.value("peak_memory", std::size_t{0});
  r.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace sm::tools
