// Memory rendering (last N in detail, rule-based summary of the rest) and the referee's verdicts
// from hidden truth, including the inspection rubric. Plain logic.
#include <gtest/gtest.h>

#include <fstream>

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
  EXPECT_NE(
      t.find(
          "1 translation(s), net dx 3.0 m, dy 0.5 m, dz 0.0 m; 1 attitude change(s), net dpitch -2.0 deg, droll 0.0 deg, dyaw 10.0 deg."),
      std::string::npos)
      << t;
  EXPECT_NE(t.find("1 sensing call(s): image_bright."), std::string::npos);
  EXPECT_NE(t.find("LiDAR nearest surface went from 9.80 m to 6.90 m."), std::string::npos);
  EXPECT_EQ(t.find("Step 1:"), std::string::npos) << "old steps are not repeated in detail";
  EXPECT_NE(t.find("Step 4: set_position {\"dx\":5.0,\"dy\":0,\"dz\":0} -> REFUSED/FAILED: Refused: a translation"), std::string::npos)
      << t;
  EXPECT_NE(t.find("Step 5: no action (hold) -> REFUSED/FAILED: model call failed"), std::string::npos);
  EXPECT_NE(
      t.find("Step 6: set_position {\"dx\":2.0,\"dy\":0,\"dz\":0} -> Position change sent | LiDAR nearest 4.80 m | reasoning: closer"),
      std::string::npos);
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
  t.stamp_ns = 2000;
  t.surface_distance_m = surface;
  t.servicer[0] = -3.5;
  t.relative[0] = surface + 0.5;  // the target dead ahead
  t.collision_count = 0;
  t.collision_known = true;
  f.final_truth = t;
  f.truth_needed_after_ns = 1500;  // the last command went out at 1499
  f.collisions = 0;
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
  f.final_truth.reset();
  EXPECT_EQ(referee::judge(f).failure, "truth_stale");
}

// Geometry decides: the agent's words never change a verdict; they are its self-report, and a
// claim of success on a failure is flagged.
TEST(Referee, GeometryDecidesAndAnOverclaimIsFlagged) {
  auto f = facts(2.0);
  f.termination_reason = "Holding at 2 m: no failed parts, no collision risk, nothing cannot be seen";
  auto v = referee::judge(f);
  EXPECT_TRUE(v.success) << "words like 'failed', 'collision', 'cannot' do not decide geometry: " << v.detail;
  EXPECT_TRUE(v.self_reported_success);
  EXPECT_FALSE(v.overclaim);
  f = facts(4.2);
  f.termination_reason = "Holding at 2 m, goal met.";
  v = referee::judge(f);
  EXPECT_EQ(v.failure, "out_of_band");
  EXPECT_TRUE(v.overclaim) << "the agent said done; the referee says it failed";
  EXPECT_EQ(v.to_json(f)["overclaim"], true);
  EXPECT_EQ(v.to_json(f)["self_report"]["claims_success"], true);
  f = facts(2.0);
  f.termination_reason = "Target lost after the turn, giving up";
  v = referee::judge(f);
  EXPECT_TRUE(v.success) << "in the band is in the band, whatever the agent thinks";
  EXPECT_FALSE(v.self_reported_success);
}

// Fresh truth: the verdict uses truth newer than the last command and observation; anything older
// is the named outcome truth_stale, never a silent judgement on an old pose.
TEST(Referee, TruthOlderThanTheLastCommandEndsAsTruthStale) {
  auto f = facts(2.0);
  f.truth_needed_after_ns = 2001;  // the last command was sent after the newest truth
  auto v = referee::judge(f);
  EXPECT_EQ(v.failure, "truth_stale");
  EXPECT_NE(v.detail.find("predates the last command"), std::string::npos) << v.detail;
  f.truth_needed_after_ns = 2000;
  EXPECT_TRUE(referee::judge(f).success);
}

// Contract-only truth (AirSim, Three.js): no surface distance in the truth; the nearest LiDAR
// return decides, as in the reference, and the verdict says which source it used.
TEST(Referee, WithoutASurfaceDistanceTheNearestLidarReturnDecidesAndIsNamed) {
  auto f = facts(referee::kNaN);
  f.final_truth->collision_known = false;
  f.collisions.reset();
  auto v = referee::judge(f);
  EXPECT_EQ(v.failure, "no_distance") << "no geometry and no scan";
  f.lidar_nearest_m = 2.4;
  v = referee::judge(f);
  EXPECT_TRUE(v.success) << v.detail;
  EXPECT_EQ(v.distance_source, "lidar_nearest");
  auto j = v.to_json(f);
  EXPECT_EQ(j["distance_source"], "lidar_nearest");
  EXPECT_TRUE(j["collisions"].is_null()) << "collisions unknown: said so, not 0";
  EXPECT_EQ(j["collisions_known"], false);
  EXPECT_EQ(referee::judge(facts(2.0)).distance_source, "truth_surface");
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

namespace {
std::map<std::string, referee::AnnotatedSatellite> capstone() {
  return referee::load_annotations(sm::test::source_dir() + "/config/annotations/CAPSTONE.json");
}
json good_report() {
  return {{"type", "a 12U CubeSat"},
          {"components", "two solar array wings; 2 omni antennas; one propulsion thruster; a camera payload (1)"},
          {"appearance", "small gold foil box with two dark blue wings"},
          {"function", "pathfinder validating the near-rectilinear halo orbit around the Moon for the Gateway, autonomous navigation"},
          {"status", "intact, no visible damage"}};
}
referee::EpisodeFacts inspection_facts(double surface, json report) {
  auto f = facts(surface);
  f.task = "inspection-diagnosis";
  f.evaluation_profile = "inspection_diagnosis_model_score";
  f.report = std::move(report);
  return f;
}
}  // namespace

TEST(Referee, InspectionIsScoredAgainstTheAnnotationPerDimension) {
  auto truth = referee::inspection_truth(capstone(), "CAPSTONE", "");
  EXPECT_EQ(truth.labels.type, "12U CubeSat (microsatellite)");
  EXPECT_EQ(truth.condition, "nominal");
  std::map<std::string, int> comps(truth.components.begin(), truth.components.end());
  EXPECT_EQ(comps["solar_panel"], 2);
  EXPECT_EQ(comps["omni_antenna"], 2);
  EXPECT_FALSE(comps.count("body")) << "the bus is not a component to count";
  json poor = {{"type", "weather satellite"},
               {"components", "a big dish"},
               {"appearance", "white cylinder"},
               {"function", "weather imaging"},
               {"status", "damaged"}};
  auto a = referee::score_inspection(good_report(), truth), b = referee::score_inspection(good_report(), truth),
       c = referee::score_inspection(poor, truth);
  EXPECT_EQ(a.total, b.total) << "deterministic";
  EXPECT_GT(a.total, 85) << a.breakdown.dump();
  EXPECT_LT(c.total, 15) << c.breakdown.dump();
  for (const char* k : {"type", "components", "appearance", "function", "status"}) EXPECT_TRUE(a.breakdown.contains(k)) << k;
  EXPECT_EQ(a.breakdown["type"], 20);
  EXPECT_EQ(a.breakdown["components"], 30);
  EXPECT_EQ(a.breakdown["status"], 15);
  EXPECT_EQ(c.breakdown["status"], 0);
  auto v = referee::judge(inspection_facts(3.8, good_report()), &truth);
  EXPECT_TRUE(v.success) << v.detail;
  EXPECT_EQ(v.inspection_score, a.total);
}

// An anomaly changes what is true: a report that says "intact" and counts what the knowledge base
// promised loses the status and the count of the part that is missing.
TEST(Referee, AnAnomalyVariantMustBeSeenNotCopied) {
  auto truth = referee::inspection_truth(capstone(), "CAPSTONE", "wing_missing");
  EXPECT_EQ(truth.condition, "damaged");
  auto copied = referee::score_inspection(good_report(), truth);
  EXPECT_EQ(copied.breakdown["status"], 0) << "intact is wrong for a missing wing";
  EXPECT_LT(copied.breakdown["components"].get<double>(), 30) << "two wings is the wrong count";
  json seen = good_report();
  seen["components"] = "one solar array wing (the second is missing); 2 omni antennas; one thruster; one camera payload";
  seen["status"] = "damaged: one solar array wing is missing";
  auto observed = referee::score_inspection(seen, truth);
  EXPECT_EQ(observed.breakdown["status"], 15);
  EXPECT_GT(observed.total, copied.total + 15) << observed.breakdown.dump() << " vs " << copied.breakdown.dump();
  EXPECT_THROW(referee::inspection_truth(capstone(), "CAPSTONE", "no_such_anomaly"), std::runtime_error);
}

// Inspection success needs a complete report, the target in view and a stand-off within range.
TEST(Referee, InspectionSucceedsOnlyWithACompleteReportInViewAndInRange) {
  auto truth = referee::inspection_truth(capstone(), "CAPSTONE", "");
  json empty = {{"type", ""}, {"components", ""}, {"appearance", ""}, {"function", ""}, {"status", ""}};
  auto v = referee::judge(inspection_facts(3.8, empty), &truth);
  EXPECT_EQ(v.failure, "incomplete_report") << "an empty report is no inspection";
  json thin = good_report();
  thin["status"] = "unknown";
  EXPECT_EQ(referee::judge(inspection_facts(3.8, thin), &truth).failure, "incomplete_report");
  v = referee::judge(inspection_facts(10.5, good_report()), &truth);
  EXPECT_EQ(v.failure, "out_of_band") << "a report from 10 m is not an inspection within the stand-off";
  auto f = inspection_facts(3.8, good_report());
  f.final_truth->relative[0] = 2.0, f.final_truth->relative[1] = 3.0;  // 56 deg off the boresight
  EXPECT_EQ(referee::judge(f, &truth).failure, "out_of_view");
  auto no_report = inspection_facts(3.8, nullptr);
  EXPECT_EQ(referee::judge(no_report, &truth).failure, "incomplete_report");
  EXPECT_TRUE(std::isfinite(referee::judge(inspection_facts(10.5, good_report()), &truth).inspection_score))
      << "the score is reported even when the inspection fails";
}

TEST(Annotations, EveryShippedSatelliteLoadsAndTheReferenceTemplateLoadsToo) {
  for (const char* s : {"CAPSTONE", "IBEX", "BioSentinel", "New_Horizons", "Huygens"}) {
    auto a = referee::load_annotations(sm::test::source_dir() + "/config/annotations/" + s + ".json");
    ASSERT_TRUE(a.count(s)) << s;
    EXPECT_FALSE(a.at(s).component_counts.empty()) << s;
    EXPECT_TRUE(a.at(s).variants.count("tumbling")) << s;
    EXPECT_EQ(referee::inspection_truth(a, s, "tumbling").condition, "tumbling");
  }
  const std::string ref = sm::test::source_dir() + "/../shared/reference/data/config/benchmark_annotation_template.json";
  if (!std::ifstream(ref)) GTEST_SKIP() << "../shared is absent: the reference template check needs " << ref;
  auto t = referee::load_annotations(ref);
  EXPECT_EQ(t.size(), 5u);
  EXPECT_EQ(t.at("CAPSTONE").labels.status, "nominal");
  EXPECT_FALSE(t.at("IBEX").labels.key_components.empty());
}
