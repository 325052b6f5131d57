// sm-lua-sandbox: runs one execute_code script in a process of its own, so that a hard wall-clock
// limit can stop it anywhere, inside a C function too (Lua's pattern matcher never reaches the
// instruction hook). Reads one JSON request on stdin
//   {"code": "...", "instructions": N, "memory_bytes": N, "wall_ms": N, "max_output_bytes": N}
// and writes one JSON result on stdout. Before it reads the script it closes every other
// descriptor, may open no file and create no process, gets no privileges and dies
// with its parent; its CPU time and address space are capped. Started by run_lua_isolated(),
// which kills it at the wall-clock limit; not meant to be run by hand.
#include <sys/prctl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "spacemind/tools/lua_sandbox.hpp"

namespace {

void limit(int resource, rlim_t soft, rlim_t hard) {
  rlimit r{soft, hard};
  setrlimit(resource, &r);
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage = "usage: sm-lua-sandbox < request.json  (started by execute_code; not meant to be run by hand)\n";
  if (argc == 2 && std::string(argv[1]) == "--help") return std::fputs(usage, stdout), 0;
  if (argc != 1 || isatty(STDIN_FILENO)) {
    std::fputs(usage, stderr);
    return 64;
  }
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() == 1) return 70;  // the parent is already gone
  prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0);
  close_range(3, ~0U, 0);

  std::string text;
  {
    char buf[65536];
    for (ssize_t n; (n = read(STDIN_FILENO, buf, sizeof buf)) > 0 && text.size() < (1u << 20);)
      text.append(buf, static_cast<std::size_t>(n));
  }
  nlohmann::json req = nlohmann::json::parse(text, nullptr, false);
  if (req.is_discarded() || !req.is_object() || !req.contains("code") || !req["code"].is_string()) {
    std::cout << nlohmann::json{{"ok", false}, {"error", "sandbox: malformed request"}}.dump() << std::endl;
    return 65;
  }
  sm::tools::SandboxLimits lim;
  lim.instructions = req.value("instructions", lim.instructions);
  lim.memory_bytes = req.value("memory_bytes", lim.memory_bytes);
  lim.wall = std::chrono::milliseconds(req.value("wall_ms", static_cast<long long>(lim.wall.count())));
  lim.max_output_bytes = req.value("max_output_bytes", lim.max_output_bytes);

  // The caps: CPU a little past the wall-clock limit (the parent kills first), address space the Lua
  // heap plus room for the program itself, no new files or processes, no core dump.
  const rlim_t cpu_s = static_cast<rlim_t>(lim.wall.count() / 1000 + 2);
  limit(RLIMIT_CPU, cpu_s, cpu_s + 1);
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  limit(RLIMIT_AS, static_cast<rlim_t>(lim.memory_bytes) + (256u << 20), static_cast<rlim_t>(lim.memory_bytes) + (256u << 20));
  limit(RLIMIT_NOFILE, 3, 3);
#else
  // A sanitizer build (scripts/sanitize.sh): ASan and TSan reserve terabytes of shadow address
  // space (the Lua allocator's own cap, memory_bytes, still holds), and the sanitizer runtime needs
  // descriptors of its own (UBSan's vptr check probes memory through a pipe, LeakSanitizer reads
  // /proc/self/maps at exit). The script still gets no io/os library and every other descriptor is closed.
  limit(RLIMIT_NOFILE, 16, 16);
#endif
  limit(RLIMIT_NPROC, 0, 0);
  limit(RLIMIT_FSIZE, 8u << 20, 8u << 20);  // stdout may be a file when run by hand
  limit(RLIMIT_CORE, 0, 0);

  sm::tools::SandboxResult r = sm::tools::run_lua(req["code"].get<std::string>(), lim);
  if (r.value.size() > lim.max_output_bytes) r.value = r.value.substr(0, lim.max_output_bytes) + "[value truncated]";
  nlohmann::json out = {{"ok", r.ok},
                        {"output", r.output},
                        {"value", r.value},
                        {"error", r.error},
                        {"instructions", r.instructions},
                        {"peak_memory", r.peak_memory},
                        {"wall_ms", r.wall_ms}};
  std::cout << out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << std::endl;
  return 0;
}
