// `spacemind prompt`: a person can read exactly what the model will see — the system message from
// the skills, the tools as the tool registry describes them, and the per-step user text.
#include <gtest/gtest.h>

#include "test_support.hpp"

using namespace std::chrono_literals;

namespace {

struct PromptRun {
  int rc;
  std::string out;
};

PromptRun prompt(std::vector<std::string> args) {
  std::vector<std::string> argv = {sm::test::spacemind_exe(), "prompt", "--domain", std::to_string(sm::test::unique_domain())};
  argv.insert(argv.end(), args.begin(), args.end());
  sm::test::Subprocess p(argv);
  int rc = p.wait_exit(60s);
  return {rc, p.output()};
}

}  // namespace

TEST(PromptCli, PrintsTheRendezvousPromptWithRegistryToolsAndTheLidarBlock) {
  PromptRun a = prompt({"--task", "rendezvous-hold-front"});
  ASSERT_EQ(a.rc, 0) << a.out;
  const std::string& o = a.out;
  EXPECT_NE(o.find("===== SYSTEM MESSAGE"), std::string::npos);
  EXPECT_NE(o.find("Activated skills: core-foundation, task-rendezvous, distance-strategy"), std::string::npos) << o;
  EXPECT_LT(o.find("===== BEGIN SKILL core-foundation ====="), o.find("===== BEGIN SKILL task-rendezvous ====="));
  // tools as the control component declares them, filtered by the hybrid_nav profile
  EXPECT_NE(o.find("\"name\": \"set_position\""), std::string::npos);
  EXPECT_NE(o.find("forward (+) / back (-), m"), std::string::npos) << "the description comes from the registry";
  EXPECT_NE(o.find("\"name\": \"terminate_navigation\""), std::string::npos);
  EXPECT_EQ(o.find("\"name\": \"execute_code\""), std::string::npos) << "hybrid_nav hides execute_code";
  EXPECT_NE(o.find("[Sensor] LiDAR: 2048 points | nearest surface distance=9.871m"), std::string::npos);
  EXPECT_NE(o.find("Mission: the target spacecraft is in view."), std::string::npos);
  PromptRun b = prompt({"--task", "rendezvous-hold-front"});
  EXPECT_EQ(a.out, b.out) << "the prompt is byte-identical run to run";
}

TEST(PromptCli, PlannerRoleGetsNoToolsAndRejectedSkillsAreExplained) {
  PromptRun p = prompt({"--task", "search-then-approach", "--mode", "prospective", "--role", "planner"});
  ASSERT_EQ(p.rc, 0) << p.out;
  EXPECT_NE(p.out.find("===== BEGIN SKILL mode-prospective-planner ====="), std::string::npos);
  EXPECT_NE(p.out.find("TOOLS: none"), std::string::npos);
  PromptRun code =
      prompt({"--task", "rendezvous-hold-front", "--tool-profile", "hybrid_nav_with_code", "--skills", "task-rendezvous,compute-strategy"});
  ASSERT_EQ(code.rc, 0) << code.out;
  EXPECT_NE(code.out.find("\"name\": \"execute_code\""), std::string::npos);
  EXPECT_NE(code.out.find("===== BEGIN SKILL compute-strategy ====="), std::string::npos);
  EXPECT_NE(code.out.find("execute_code runs a short Lua script"), std::string::npos) << "code guidance in the task text";
  PromptRun bad = prompt({"--task", "rendezvous-hold-front", "--skills", "task-rendezvous,compute-strategy"});
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.out.find("needs tool 'execute_code'"), std::string::npos) << bad.out;
  PromptRun unknown = prompt({"--task", "dock"});
  EXPECT_EQ(unknown.rc, 2);
  EXPECT_NE(unknown.out.find("unknown task 'dock'"), std::string::npos) << unknown.out;
}
