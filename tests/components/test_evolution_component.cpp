// evolution.Evolution over a real bus with the stand-in over real HTTP: a failed episode's verdict
// leads to a reflection, a gated mutation in the workspace and a MutationRecord; a succeeded one to
// a recorded no_change. (The stand-in is a rule-based pilot, not a VLM.)
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

#include "spacemind/core/topics.hpp"
#include "spacemind/evolution/store.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

class EvolutionComponentTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    const int port = sm::test::free_loopback_port();
    standin_ = std::make_unique<sm::test::Subprocess>(std::vector<std::string>{SM_STANDIN_EXE, "--port", std::to_string(port)});
    ASSERT_TRUE(standin_->wait_for_output("listening", 10s)) << standin_->output();
    ws_ = fs::temp_directory_path() / ("sm-evo-component-" + std::to_string(::getpid()));
    fs::remove_all(ws_);
    mutations_ = reader<sm::MutationRecord>(sm::topics::kMutationRecord, sm::bus::QosPreset::Record);
    evo_ = sm::test::start_component(*host_, "evolution.Evolution", "evolution",
                                     {{"workspace", ws_.string()},
                                      {"task", "rendezvous-hold-front"},
                                      {"mode", "standard"},
                                      {"model", "standin"},
                                      {"base_url", "http://127.0.0.1:" + std::to_string(port) + "/v1"}});
    ASSERT_TRUE(evo_);
    steps_ = std::make_unique<sm::bus::Writer<sm::StepRecord>>(*world_, sm::topics::kStepRecord, sm::bus::QosPreset::Record);
    status_ = std::make_unique<sm::bus::Writer<sm::EpisodeStatus>>(*world_, sm::topics::kEpisodeStatus, sm::bus::QosPreset::State);
    results_ = std::make_unique<sm::bus::Writer<sm::EpisodeResult>>(*world_, sm::topics::kEpisodeResult, sm::bus::QosPreset::Result);
    ASSERT_TRUE(results_->wait_for_match(1, 10s));
    ASSERT_TRUE(steps_->wait_for_match(1, 10s));
    ASSERT_TRUE(mutations_->wait_for_match(1, 10s));
  }
  void TearDown() override {
    if (evo_) evo_->stop();
    evo_.reset();
    fs::remove_all(ws_);
  }
  void episode(const std::string& id, bool success, const std::string& failure) {
    sm::EpisodeStatus s;
    s.episode_id(id);
    s.state(sm::EPISODE_STARTING);
    s.summary_json(R"({"tool_profile": "hybrid_nav", "learned_skills": []})");
    status_->write(s);
    for (unsigned i = 1; i <= 3; ++i) {
      sm::StepRecord r;
      r.episode_id(id);
      r.step(i);
      r.tool(i < 3 ? "set_position" : "terminate_navigation");
      r.tool_ok(true);
      steps_->write(r);
    }
    sm::EpisodeResult v;
    v.episode_id(id);
    v.task("rendezvous-hold-front");
    v.mode("standard");
    v.satellite("CAPSTONE");
    v.success(success);
    v.failure(failure);
    v.detail(success ? "held at 2.1 m" : "ended 4.2 m from the surface");
    v.steps(3);
    v.final_surface_distance_m(success ? 2.1 : 4.2);
    results_->write(v);
  }
  std::optional<sm::MutationRecord> next_mutation(const std::string& id) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline)
      if (auto m = mutations_->take_wait(200ms); m && m->episode_id() == id) return m;
    return std::nullopt;
  }

  std::unique_ptr<sm::test::Subprocess> standin_;
  fs::path ws_;
  std::unique_ptr<sm::Component> evo_;
  std::unique_ptr<sm::bus::Reader<sm::MutationRecord>> mutations_;
  std::unique_ptr<sm::bus::Writer<sm::StepRecord>> steps_;
  std::unique_ptr<sm::bus::Writer<sm::EpisodeStatus>> status_;
  std::unique_ptr<sm::bus::Writer<sm::EpisodeResult>> results_;
};

}  // namespace

TEST_F(EvolutionComponentTest, AFailedEpisodeBecomesAGatedLearnedSkillAndAMutationRecord) {
  episode("evo-1", false, "out_of_band");
  auto m = next_mutation("evo-1");
  ASSERT_TRUE(m) << standin_->output();
  EXPECT_EQ(m->action(), "create");
  EXPECT_TRUE(m->applied()) << m->reason();
  EXPECT_EQ(m->gate_result(), "ok");
  EXPECT_EQ(m->skill_name(), "rendezvous-hold-front-standard-lesson");
  EXPECT_EQ(m->version(), 1u);
  EXPECT_NE(standin_->output().find("call=reflect"), std::string::npos) << "one reflection call, text only";
  sm::evolution::LearnedStore store(ws_.string(), "rendezvous-hold-front");
  const auto learned = store.learned();
  ASSERT_EQ(learned.size(), 1u);
  EXPECT_EQ(learned[0].task_scope, std::vector<std::string>{"rendezvous-hold-front"});
  EXPECT_EQ(learned[0].run_mode_scope, std::vector<std::string>{"standard"});
  const auto audit = store.audit();
  ASSERT_EQ(audit.size(), 1u);
  EXPECT_EQ(audit[0]["episode_id"], "evo-1");
  ASSERT_EQ(store.outcomes().size(), 1u);
  EXPECT_EQ(store.outcomes()[0]["failure"], "out_of_band");

  // the same lesson again is caught by the gate, not written twice
  episode("evo-2", false, "out_of_band");
  auto again = next_mutation("evo-2");
  ASSERT_TRUE(again);
  EXPECT_FALSE(again->applied()) << again->action() << " " << again->skill_name();
  EXPECT_EQ(again->gate_result(), "duplicate") << again->reason();
  EXPECT_EQ(store.learned().size(), 1u);
  // a success proposes nothing
  episode("evo-3", true, "");
  auto none = next_mutation("evo-3");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->action(), "no_change");
  EXPECT_FALSE(none->applied());
  EXPECT_EQ(store.audit().size(), 3u) << "every proposal is audited";
}
