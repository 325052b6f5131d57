// The episode record (libs/record): summary.json's schema, version and atomic write; steps.jsonl
// and the other .jsonl files read whole lines only, unreadable ones counted; the step statistics a
// campaign keeps; frame names. Plain files in a temp folder.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "spacemind/record/episode_record.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
namespace rec = sm::record;
using nlohmann::json;

namespace {

fs::path fresh_folder(const std::string& name) {
  const fs::path d = fs::path(sm::test::temp_dir()) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& f, const std::string& text) { std::ofstream(f) << text; }

rec::Summary sample() {
  rec::Summary s{"ep-1", "rendezvous", "capstone", "hybrid", "C1", false, "timeout", "hit max_steps", 12, "referee"};
  s.fields["final_surface_distance_m"] = 2.5;
  s.fields["truth_basis"] = "full";
  return s;
}

}  // namespace

TEST(EpisodeRecord, ASummaryWrittenIsReadBackFieldForFieldWithItsSchemaVersion) {
  const fs::path d = fresh_folder("record-roundtrip");
  std::string err;
  ASSERT_TRUE(rec::write_summary(d, sample(), &err)) << err;
  const json raw = sm::test::read_json_file((d / "summary.json").string());
  EXPECT_EQ(raw["schema_version"], rec::kSummaryVersion);
  EXPECT_EQ(raw["final_surface_distance_m"], 2.5);
  const auto r = rec::read_summary(d);
  ASSERT_TRUE(r.present);
  ASSERT_TRUE(r.summary) << r.error;
  EXPECT_EQ(r.summary->episode_id, "ep-1");
  EXPECT_EQ(r.summary->task, "rendezvous");
  EXPECT_EQ(r.summary->condition, "C1");
  EXPECT_FALSE(r.summary->success);
  EXPECT_EQ(r.summary->failure, "timeout");
  EXPECT_EQ(r.summary->steps, 12u);
  EXPECT_EQ(r.summary->verdict_source, "referee");
  EXPECT_EQ(r.summary->fields.at("truth_basis"), "full");
  EXPECT_FALSE(r.summary->fields.contains("schema_version")) << "the version is the record's, not a free field";
  EXPECT_EQ(rec::to_json(*r.summary), raw);
  // nothing but the summary in the folder: the temp file was renamed
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 1);
}

TEST(EpisodeRecord, ASuccessHasANullFailureInTheFileAsTheRefereeHasAlwaysWrittenIt) {
  rec::Summary s = sample();
  s.success = true;
  s.failure.clear();
  EXPECT_TRUE(rec::to_json(s)["failure"].is_null());
  const auto back = rec::summary_from_json(rec::to_json(s), nullptr);
  ASSERT_TRUE(back);
  EXPECT_TRUE(back->failure.empty());
}

TEST(EpisodeRecord, FreeFieldsCannotOverrideTheSchemasFields) {
  rec::Summary s = sample();
  s.fields["success"] = true;
  s.fields["episode_id"] = "other";
  const json j = rec::to_json(s);
  EXPECT_EQ(j["success"], false);
  EXPECT_EQ(j["episode_id"], "ep-1");
}

TEST(EpisodeRecord, ASummaryThatBreaksTheSchemaIsAnErrorNamingTheField) {
  std::string err;
  json j = rec::to_json(sample());
  j.erase("episode_id");
  EXPECT_FALSE(rec::summary_from_json(j, &err));
  EXPECT_NE(err.find("episode_id"), std::string::npos) << err;
  j = rec::to_json(sample());
  j["success"] = "yes";
  EXPECT_FALSE(rec::summary_from_json(j, &err));
  EXPECT_NE(err.find("success"), std::string::npos) << err;
  j = rec::to_json(sample());
  j["steps"] = -3;
  EXPECT_FALSE(rec::summary_from_json(j, &err));
  EXPECT_NE(err.find("steps"), std::string::npos) << err;
  j = rec::to_json(sample());
  j["schema_version"] = rec::kSummaryVersion + 1;
  EXPECT_FALSE(rec::summary_from_json(j, &err));
  EXPECT_NE(err.find("schema_version"), std::string::npos) << err;
  EXPECT_FALSE(rec::summary_from_json(json::array(), &err));
}

TEST(EpisodeRecord, ASummaryFromBeforeVersionOneIsReadAsVersionOne) {
  const fs::path d = fresh_folder("record-old");
  write_text(d / "summary.json", R"({"episode_id":"e","task":"search","success":true,"failure":null,"steps":3,"delta_v_used":1.5})");
  const auto r = rec::read_summary(d);
  ASSERT_TRUE(r.summary) << r.error;
  EXPECT_TRUE(r.summary->success);
  EXPECT_EQ(r.summary->steps, 3u);
  EXPECT_EQ(r.summary->fields.at("delta_v_used"), 1.5);
}

TEST(EpisodeRecord, AMissingOrTornSummaryIsToldApart) {
  const fs::path d = fresh_folder("record-missing");
  auto r = rec::read_summary(d);
  EXPECT_FALSE(r.present);
  EXPECT_FALSE(r.summary);
  write_text(d / "summary.json", R"({"episode_id":"e","task")");
  r = rec::read_summary(d);
  EXPECT_TRUE(r.present);
  EXPECT_FALSE(r.summary);
  EXPECT_NE(r.error.find("not valid JSON"), std::string::npos) << r.error;
}

TEST(EpisodeRecord, StepsAreReadWholeLineByLineAndUnreadableLinesAreCounted) {
  const fs::path d = fresh_folder("record-steps");
  std::string err;
  ASSERT_TRUE(rec::append_step(
      d, {{"step", 1}, {"tool", "move_forward"}, {"tool_ok", true}, {"model_latency_s", 0.5}, {"stamp_ns", 1'000'000'000}}, false, &err))
      << err;
  ASSERT_TRUE(rec::append_step(
      d, {{"step", 2}, {"tool", "move_forward"}, {"tool_ok", false}, {"model_latency_s", 1.5}, {"stamp_ns", 3'000'000'000}}, false, &err))
      << err;
  {
    std::ofstream f(d / "steps.jsonl", std::ios::app);
    f << "\n"
      << "[1,2]\n"
      << "{\"step\": 3, \"tool\": \"\"}\n"
      << "{\"torn";
  }
  const auto r = rec::read_steps(d);
  ASSERT_EQ(r.steps.size(), 3u);
  EXPECT_EQ(r.unreadable, 2u) << "the array and the torn last line";
  EXPECT_EQ(r.steps[2]["step"], 3);
  EXPECT_EQ(rec::count_steps(d), 3u);
  const rec::StepStats st = rec::step_stats(d);
  EXPECT_EQ(st.stats["records"], 3);
  EXPECT_EQ(st.stats["tools"]["move_forward"], 2);
  EXPECT_EQ(st.stats["tools"]["(no action)"], 1);
  EXPECT_EQ(st.stats["refused_or_failed"], 1);
  EXPECT_DOUBLE_EQ(st.stats["model_latency_mean_s"].get<double>(), 1.0);
  ASSERT_TRUE(st.first_stamp_s && st.last_stamp_s && st.first_model_s);
  EXPECT_DOUBLE_EQ(*st.first_stamp_s, 1.0);
  EXPECT_DOUBLE_EQ(*st.last_stamp_s, 3.0);
  EXPECT_DOUBLE_EQ(*st.first_model_s, 0.5);
}

TEST(EpisodeRecord, AnEmptyFolderHasNoStepsAndNullStatistics) {
  const fs::path d = fresh_folder("record-empty");
  EXPECT_EQ(rec::count_steps(d), 0u);
  const auto st = rec::step_stats(d);
  EXPECT_EQ(st.stats["records"], 0);
  EXPECT_TRUE(st.stats["model_latency_median_s"].is_null());
  EXPECT_FALSE(st.first_stamp_s);
}

TEST(EpisodeRecord, FramesAreNamedByStepAndTypeAndWrittenWhole) {
  EXPECT_EQ(rec::frame_name(7, "image/png"), "step_007.png");
  EXPECT_EQ(rec::frame_name(123, "image/jpeg"), "step_123.jpg");
  const fs::path d = fresh_folder("record-frames");
  std::string err;
  ASSERT_TRUE(rec::write_frame(d, rec::frame_name(1, "image/png"), "PNGBYTES", &err)) << err;
  EXPECT_EQ(sm::test::read_file(rec::EpisodeFolder{d}.frame("step_001.png").string()), "PNGBYTES");
}

TEST(EpisodeRecord, ALineWithInvalidUtf8IsStillAppendedWhole) {
  const fs::path d = fresh_folder("record-utf8");
  std::string err;
  ASSERT_TRUE(rec::append_line(d / "sim-truth.jsonl", {{"why", std::string("bad \xff byte")}}, false, &err)) << err;
  const auto r = rec::read_jsonl(d / "sim-truth.jsonl");
  ASSERT_EQ(r.steps.size(), 1u);
  EXPECT_EQ(r.unreadable, 0u);
}
