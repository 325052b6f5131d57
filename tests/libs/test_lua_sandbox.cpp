// execute_code's Lua sandbox: results, and every way out that must be closed.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include "spacemind/tools/lua_sandbox.hpp"

using sm::tools::run_lua;
using sm::tools::SandboxLimits;

TEST(LuaSandbox, ReturnsPrintedTextAndTheLastExpression) {
  auto r = run_lua("local d = math.sqrt(3^2 + 4^2)\nprint('distance', d)\nd * 2");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.output, "distance\t5.0\n");
  EXPECT_EQ(r.value, "10.0");
  auto t = run_lua("return {1,2,3}");
  ASSERT_TRUE(t.ok);
  EXPECT_EQ(t.value.rfind("table:", 0), 0u);
  auto none = run_lua("x = 1");
  ASSERT_TRUE(none.ok) << none.error;
  EXPECT_EQ(none.value, "");
}

TEST(LuaSandbox, SyntaxAndRuntimeErrorsAreReported) {
  auto r = run_lua("local = 3");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("code:1"), std::string::npos) << r.error;
  auto e = run_lua("error('bad things')");
  EXPECT_FALSE(e.ok);
  EXPECT_NE(e.error.find("bad things"), std::string::npos);
}

TEST(LuaSandbox, NoFileProcessOrNetworkAccessExists) {
  const std::string secret = (std::filesystem::temp_directory_path() / "sm_sandbox_secret.txt").string();
  std::ofstream(secret) << "secret";
  const std::vector<std::string> attempts = {
      "return io.open('" + secret + "')",   "return os.execute('id')",           "return io.popen('id')",
      "return os.remove('" + secret + "')", "return require('socket')",          "return package.loadlib('libc.so.6', 'system')",
      "return dofile('" + secret + "')",    "return loadfile('" + secret + "')", "return debug.getregistry()",
      "return string.dump(print)",          "return collectgarbage('count')",
  };
  for (const std::string& code : attempts) {
    auto r = run_lua(code);
    EXPECT_FALSE(r.ok) << code << " succeeded with " << r.value;
    EXPECT_NE(r.error.find("nil"), std::string::npos) << code << ": " << r.error;
  }
  // Bytecode is refused by load (it could corrupt the VM).
  auto bc = run_lua("return load('\\27Lua\\84\\0')");
  ASSERT_TRUE(bc.ok) << bc.error;
  EXPECT_EQ(bc.value.rfind("nil", 0), 0u) << bc.value;
  EXPECT_NE(bc.value.find("binary"), std::string::npos) << bc.value;
  // Text chunks still load, inside the same sandbox.
  auto txt = run_lua("return load('return io')()");
  ASSERT_TRUE(txt.ok);
  EXPECT_EQ(txt.value, "nil");
  std::ifstream in(secret);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "secret") << "the file is untouched";
  std::filesystem::remove(secret);
}

TEST(LuaSandbox, InstructionBudgetStopsInfiniteLoopsEvenUnderPcall) {
  SandboxLimits lim;
  lim.instructions = 2'000'000;
  lim.wall = std::chrono::milliseconds(10'000);
  auto r = run_lua("while true do end", lim);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("instruction budget"), std::string::npos) << r.error;
  auto p = run_lua("while true do pcall(function() while true do end end) end", lim);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.error.find("instruction budget"), std::string::npos) << p.error;
  auto c = run_lua("while true do coroutine.resume(coroutine.create(function() while true do end end)) end", lim);
  EXPECT_FALSE(c.ok);
  EXPECT_LT(c.instructions, lim.instructions + 10'000'000);
}

TEST(LuaSandbox, MemoryCapStopsAllocationBombs) {
  SandboxLimits lim;
  lim.memory_bytes = 8 * 1024 * 1024;
  auto r = run_lua("local t = {} for i = 1, 1e9 do t[i] = string.rep('x', 1000) .. i end", lim);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("memory"), std::string::npos) << r.error;
  EXPECT_LE(r.peak_memory, lim.memory_bytes);
  auto big = run_lua("return #string.rep('x', 1e9)", lim);
  EXPECT_FALSE(big.ok);
}

TEST(LuaSandbox, WallClockLimitStopsSlowScripts) {
  SandboxLimits lim;
  lim.instructions = 1'000'000'000'000LL;
  lim.wall = std::chrono::milliseconds(200);
  auto r = run_lua("local s = 0 while true do s = s + 1 end", lim);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("wall-clock limit of 200 ms"), std::string::npos) << r.error;
  EXPECT_LT(r.wall_ms, 1000);
}

TEST(LuaSandbox, OutputIsCappedAndRunsShareNothing) {
  SandboxLimits lim;
  lim.max_output_bytes = 100;
  auto r = run_lua("for i = 1, 1000 do print('line', i) end", lim);
  ASSERT_TRUE(r.ok);
  EXPECT_LE(r.output.size(), 100u + 32u);
  EXPECT_NE(r.output.find("[output truncated]"), std::string::npos);
  ASSERT_TRUE(run_lua("leak = 42").ok);
  EXPECT_EQ(run_lua("return leak").value, "nil") << "globals do not survive between runs";
}

// ------------------------------------------------------------ in its own process (execute_code)

// The hook never fires inside a C function: in-process, this pattern ran 5 s against a 2 s limit
// (250 characters: more than 30 s). In the sandbox program it is killed at the limit.
TEST(IsolatedSandbox, APatternMatchInsideCIsStoppedAtTheWallClockLimit) {
  ASSERT_FALSE(sm::tools::sandbox_helper().empty()) << "sm-lua-sandbox was not built beside the tests";
  SandboxLimits lim;
  lim.wall = std::chrono::milliseconds(2000);
  for (int n : {150, 250}) {
    auto r = sm::tools::run_lua_isolated("return string.find(string.rep('a'," + std::to_string(n) + "),'.-.-.-.-b')", lim);
    EXPECT_FALSE(r.ok) << n;
    EXPECT_NE(r.error.find("wall-clock limit of 2000 ms exceeded"), std::string::npos) << r.error;
    EXPECT_LT(r.wall_ms, 2800) << n << " characters";
    EXPECT_GE(r.wall_ms, 1900) << "it ran until its limit";
  }
}

TEST(IsolatedSandbox, GivesWhatTheRuntimeGivesAndKeepsItsLimits) {
  auto r = sm::tools::run_lua_isolated("local d = math.sqrt(3^2 + 4^2)\nprint('distance', d)\nd * 2");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.output, "distance\t5.0\n");
  EXPECT_EQ(r.value, "10.0");
  auto e = sm::tools::run_lua_isolated("error('bad things')");
  EXPECT_FALSE(e.ok);
  EXPECT_NE(e.error.find("bad things"), std::string::npos);
  SandboxLimits small;
  small.instructions = 100000;
  auto loop = sm::tools::run_lua_isolated("while true do end", small);
  EXPECT_FALSE(loop.ok);
  EXPECT_NE(loop.error.find("instruction budget"), std::string::npos) << loop.error;
  small.memory_bytes = 4 << 20;
  auto big = sm::tools::run_lua_isolated("return #string.rep('x', 64 * 1024 * 1024)", small);
  EXPECT_FALSE(big.ok);
  EXPECT_NE(big.error.find("memory limit"), std::string::npos) << big.error;
  auto huge = sm::tools::run_lua_isolated("return string.rep('v', 1000000)");
  ASSERT_TRUE(huge.ok) << huge.error;
  EXPECT_LE(huge.value.size(), SandboxLimits{}.max_output_bytes + 64) << "a huge value comes back capped";
  auto utf = sm::tools::run_lua_isolated("return '\\xff\\xfe'");
  EXPECT_TRUE(utf.ok) << "bytes that are not UTF-8 do not break the reply: " << utf.error;
}

// Scripts in flight at once do not wait for each other.
TEST(IsolatedSandbox, ScriptsRunSideBySide) {
  SandboxLimits lim;
  lim.wall = std::chrono::milliseconds(1500);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> ts;
  std::atomic<int> stopped{0};
  for (int i = 0; i < 3; ++i)
    ts.emplace_back([&] {
      auto r = sm::tools::run_lua_isolated("return string.find(string.rep('a',250),'.-.-.-.-b')", lim);
      if (!r.ok && r.error.find("wall-clock") != std::string::npos) ++stopped;
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(stopped, 3);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.5);
}
