// execute_code's Lua sandbox: results, and every way out that must be closed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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
           "return io.open('" + secret + "')",
           "return os.execute('id')",
           "return io.popen('id')",
           "return os.remove('" + secret + "')",
           "return require('socket')",
           "return package.loadlib('libc.so.6', 'system')",
           "return dofile('" + secret + "')",
           "return loadfile('" + secret + "')",
           "return debug.getregistry()",
           "return string.dump(print)",
           "return collectgarbage('count')",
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
