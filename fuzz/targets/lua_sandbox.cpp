// The execute_code runtime (libs/tools run_lua, what sm-lua-sandbox runs): a fuzzed script under
// its limits. Every limit must hold: a run ends within its wall-clock limit (plus slack for the
// sanitizers), its heap stays under the memory cap and its output under the output cap. A fuzzer
// "timeout" or "out-of-memory" here is a limit that does not hold.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

#include "spacemind/tools/lua_sandbox.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string code(reinterpret_cast<const char*>(data), size);
  sm::tools::SandboxLimits limits;
  limits.instructions = 2'000'000;
  limits.memory_bytes = 16 * 1024 * 1024;
  limits.wall = std::chrono::milliseconds(1000);
  limits.max_output_bytes = 16 * 1024;
  const auto r = sm::tools::run_lua(code, limits);
  if (r.peak_memory > limits.memory_bytes) __builtin_trap();
  if (r.output.size() > limits.max_output_bytes + 64) __builtin_trap();
  if (!r.ok && r.error.empty()) __builtin_trap();
  if (r.wall_ms > 5.0 * static_cast<double>(limits.wall.count())) __builtin_trap();  // the clock limit did not stop it
  return 0;
}
