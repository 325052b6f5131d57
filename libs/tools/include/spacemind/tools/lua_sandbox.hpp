// The execute_code runtime: embedded Lua 5.4 with only pure libraries (base without file loading,
// string without dump, table, math, utf8, coroutine). No io, os, package or debug: no file, process
// or network access exists to be reached. Every run has an instruction budget, a memory cap and a
// wall-clock limit, and returns what it printed plus the value of its last expression.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace sm::tools {

struct SandboxLimits {
  long long instructions = 50'000'000;          // VM instructions (checked every 1000)
  std::size_t memory_bytes = 64 * 1024 * 1024;  // total Lua heap
  std::chrono::milliseconds wall{2000};
  std::size_t max_output_bytes = 64 * 1024;  // printed text kept
};

struct SandboxResult {
  bool ok = false;
  std::string output;  // what print() wrote
  std::string value;   // tostring of the last expression's value(s), empty when none
  std::string error;   // when !ok: the Lua error, or which limit stopped the script
  long long instructions = 0;
  std::size_t peak_memory = 0;
  double wall_ms = 0;
};

// Runs one script in a fresh Lua state (nothing survives between runs), in this process. The
// instruction hook cannot interrupt a C function (a pattern match, string.rep): use it only where a
// stall harms nobody else (the sandbox program itself, tests of the runtime).
SandboxResult run_lua(const std::string& code, const SandboxLimits& limits = {});

// Runs one script in the sm-lua-sandbox program (its own process: no other descriptors, no new
// files or processes, CPU and address space capped), killed at limits.wall plus 300 ms wherever it
// is. What execute_code uses. Without the program it runs nothing and says so in error.
SandboxResult run_lua_isolated(const std::string& code, const SandboxLimits& limits = {});
// Where sm-lua-sandbox was found (beside the running program, or in <home>/../../bin); "" if nowhere.
std::string sandbox_helper();

}  // namespace sm::tools
