// Memory rendering (last N in detail, rule-based summary of the rest) and the referee's verdicts
// from hidden truth, including the inspection rubric. Plain logic.
#include <gtest/gtest.h>

#include "memory.hpp"
#include "referee.hpp"
#include "support/test_support.hpp"

using namespace sm;
using nlohmann::json;

TEST(EpisodeMemory, RecentStepsInDetailOlderOnesSummarized) {
  memory::EpisodeMemory m(3);
  EXPECT_EQ(m.render(), "");
  m.add({1, "set_position", R"({"dx":3.0,"dy":0.5,"dz":0})", "Position change sent", "far away", true, 9.8});
  m.add({2, "set_attitude", R"({"dpitch":-2,"droll":0,"dyaw":10})", "Attitude change sent", "", true, 6.9});
  m.add({3, "image_bright", "{}", "mean 0.4", "", true, std::nullopt});
  m.add({4, "set_position", R"({"dx":5.0,"dy":0,"dz":0})", "Refused: a translation of 5.00 m exceeds the 3.00 m limit", "", false, 6.8});
  m.add({5, "", "{}", "model call failed: HTTP 503", "", false, 6.8});
  m.add({6, "set_position", R"({"dx":2.0,"dy":0,"dz":0})", "Position change sent", "closer", true, 4.8});
  const std::string t = m.render();
  EXPECT_EQ(m.detailed_count(), 3u);
  EXPECT_EQ(m.summarized_count(), 3u);
  EXPECT_NE(t.find("Summary of steps 1-3:"), std::string::npos) << t;
  EXPECT_NE(t.find("1 translation(s), net dx 3.0 m, dy 0.5 m, dz 0.0 m; 1 attitude change(s), net dpitch -2.0 deg, droll 0.0 deg, dyaw 10.0 deg."), std::string::npos) << t;
  EXPECT_NE(t.find("1 sensing call(s): image_bright."), std::string::npos);
  EXPECT_NE(t.find("LiDAR nearest surface went from 9.80 m to 6.90 m."), std::string::npos);
  EXPECT_EQ(t.find("Step 1:"), std::string::npos) << "old steps are not repeated in detail";
  EXPECT_NE(t.find("Step 4: set_position {\"dx\":5.0,\"dy\":0,\"dz\":0} -> REFUSED/FAILED: Refused: a translation"), std::string::npos) << t;
  EXPECT_NE(t.find("Step 5: no action (hold) -> REFUSED/FAILED: model call failed"), std::string::npos);
  EXPECT_NE(t.find("Step 6: set_position {\"dx\":2.0,\"dy\":0,\"dz\":0} -> Position change sent | LiDAR nearest 4.80 m | reasoning: closer"), std::string::npos);
  EXPECT_LT(t.find("Summary of steps"), t.find("Recent steps:"));
  // a model's summary of steps 1-2 stands for them; step 3 keeps the rule-based summary
  const std::string h = m.render("Summary of steps 1-2 (model):\nclosed 3 m, turned 10 deg\n", 2);
  EXPECT_NE(h.find("closed 3 m, turned 10 deg"), std::string::npos) << h;
  EXPECT_NE(h.find("Summary of steps 3-3:"), std::string::npos) << h;
  EXPECT_EQ(h.find("Summary of steps 1-3:"), std::string::npos);
  EXPECT_NE(h.find("Step 6: set_position"), std::string::npos);
}

namespace {

referee::EpisodeFacts facts(double surface, bool terminated = true) {
  referee::EpisodeFacts f;
  f.task = "rendezvous-hold-front";
  f.evaluation_profile = "final_distance_band_success";
  f.terminated = terminated;
  f.termination_reason = "holding at about 2 m";
  f.steps = 7;
  referee::Truth t;
  t.surface_distance_m = surface;
  t.servicer[0] = -3.5;
  t.collision_count = 0;
  f.final_truth = t;
  return f;
}

}  // namespace

TEST(Referee, TheDistanceBandDecidesNavigation) {
  EXPECT_TRUE(referee::judge(facts(2.0)).success);
  EXPECT_TRUE(referee::judge(facts(1.0)).success);
  EXPECT_TRUE(referee::judge(facts(3.0)).success);
  EXPECT_EQ(referee::judge(facts(0.8)).failure, "overshoot");
  EXPECT_EQ(referee::judge(facts(3.4)).failure, "out_of_band");
}

TEST(Referee, FailuresAreNamed) {
  auto f = facts(2.0);
  f.collisions = 1;
  EXPECT_EQ(referee::judge(f).failure, "collision");
  f = facts(2.0);
  f.delta_v_budget = 5, f.delta_v_used = 6;
  EXPECT_EQ(referee::judge(f).failure, "delta_v_exceeded") << "a delta-v overrun fails even inside the band";
  f = facts(2.0, false);
  f.agent_failure = "timeout";
  EXPECT_EQ(referee::judge(f).failure, "timeout");
  f.agent_failure = "no_tool_calls";
  EXPECT_EQ(referee::judge(f).failure, "no_tool_calls");
  f.agent_failure = "aborted", f.agent_detail = "sensor_loss";
  EXPECT_EQ(referee::judge(f).failure, "aborted");
  f = facts(2.0);
  f.termination_reason = "Target lost after the turn";
  EXPECT_EQ(referee::judge(f).failure, "target_lost") << "a reason admitting failure is not a success";
  f = facts(2.0);
  f.final_truth.reset();
  EXPECT_EQ(referee::judge(f).failure, "aborted");
}

TEST(Referee, FlyAroundNeedsTheOverheadCone) {
  auto f = facts(2.0);
  f.evaluation_profile = "final_cone_position_success";
  f.final_truth->servicer[0] = 0.5, f.final_truth->servicer[1] = 0, f.final_truth->servicer[2] = -5;  // 5 m up, ~6 deg off
  EXPECT_TRUE(referee::judge(f).success) << referee::judge(f).detail;
  f.final_truth->servicer[0] = -5, f.final_truth->servicer[2] = -2;  // mostly in front
  EXPECT_EQ(referee::judge(f).failure, "out_of_band");
  f.final_truth->servicer[0] = 0, f.final_truth->servicer[2] = -8;  // too far
  EXPECT_EQ(referee::judge(f).failure, "out_of_band");
}

TEST(Referee, InspectionRubricIsDeterministicAndRewardsTruth) {
  const std::string root = sm::test::source_dir();
  auto truth = referee::inspection_truth("CAPSTONE", root + "/config/sim/satellites.json", root + "/config/knowledge");
  EXPECT_EQ(truth.type, "12U CubeSat");
  std::map<std::string, int> comps(truth.components.begin(), truth.components.end());
  EXPECT_EQ(comps["solar_panel"], 2);
  EXPECT_EQ(comps["omni_antenna"], 2);
  EXPECT_EQ(comps["thruster"], 1);
  EXPECT_FALSE(comps.count("body")) << "the bus is not a component to count";
  json good = {{"type", "a 12U CubeSat"},
               {"components", "two solar array wings; 2 omni antennas; one propulsion thruster; a camera payload (1)"},
               {"appearance", "small gold foil box with wings"},
               {"function", "cislunar navigation pathfinder for the lunar gateway halo orbit"},
               {"status", "intact, no visible damage"}};
  json poor = {{"type", "weather satellite"}, {"components", "a big dish"}, {"appearance", "white cylinder"}, {"function", "weather imaging"}, {"status", "damaged"}};
  auto a = referee::score_inspection(good, truth), b = referee::score_inspection(good, truth), c = referee::score_inspection(poor, truth);
  EXPECT_EQ(a.total, b.total) << "deterministic";
  EXPECT_GT(a.total, 85) << a.breakdown.dump();
  EXPECT_LT(c.total, 15) << c.breakdown.dump();
  EXPECT_EQ(a.breakdown["type"], 20);
  EXPECT_EQ(a.breakdown["components"], 30);
  EXPECT_EQ(a.breakdown["status"], 15);
  EXPECT_EQ(c.breakdown["status"], 0);
  auto f = facts(3.8);
  f.task = "inspection-diagnosis";
  f.evaluation_profile = "inspection_diagnosis_model_score";
  f.report = good;
  auto v = referee::judge(f, &truth);
  EXPECT_TRUE(v.success);
  EXPECT_EQ(v.inspection_score, a.total);
  f.report = nullptr;
  EXPECT_EQ(referee::judge(f, &truth).failure, "aborted") << "no report, no inspection";
}
