// referee.Referee over a real bus (issue 25 item 8): the verdict records the limits it was judged
// with and what it was judged without (a ledger that never came for the last motion), and a limit
// cannot be changed while an episode is flown or judged.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include <nlohmann/json.hpp>

#include "spacemind/core/topics.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;

namespace {

class RefereeComponentTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    status_ = writer<sm::EpisodeStatus>(sm::topics::kEpisodeStatus, sm::bus::QosPreset::State);
    truth_ = writer<sm::PoseTruth>(sm::topics::kPoseTruth, sm::bus::QosPreset::State);
    results_ = reader<sm::EpisodeResult>(sm::topics::kEpisodeResult, sm::bus::QosPreset::Result);
    referee_ = sm::test::start_component(*host_, "referee.Referee", "referee", {{"satellite", "CAPSTONE"}, {"truth_wait_s", "0.5"}});
    ASSERT_TRUE(referee_);
    commands_ = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*world_, sm::topics::kCommandService);
    ASSERT_TRUE(commands_->wait_for_service(10s));
    ASSERT_TRUE(status_->wait_for_match(1, 10s));
    ASSERT_TRUE(truth_->wait_for_match(1, 10s));
    ASSERT_TRUE(results_->wait_for_match(1, 10s));
  }
  void TearDown() override {
    commands_.reset();
    if (referee_) referee_->stop();
  }
  sm::CommandAck set_param(const std::string& name, const std::string& value) {
    sm::Command c;
    c.target("referee");
    c.name("set_param");
    c.args_json(json{{"name", name}, {"value", value}}.dump());
    auto ack = commands_->call(c, 10s);
    EXPECT_TRUE(ack.has_value()) << name;
    return ack ? *ack : sm::CommandAck{};
  }
  void status(const std::string& id, sm::EpisodeState state, const json& summary = json::object()) {
    sm::EpisodeStatus s;
    s.episode_id(id);
    s.task("rendezvous-hold-front");
    s.mode("standard");
    s.state(state);
    s.summary_json(summary.dump());
    ASSERT_TRUE(status_->write(s));
  }
  std::unique_ptr<sm::bus::Writer<sm::EpisodeStatus>> status_;
  std::unique_ptr<sm::bus::Writer<sm::PoseTruth>> truth_;
  std::unique_ptr<sm::bus::Reader<sm::EpisodeResult>> results_;
  std::unique_ptr<sm::Component> referee_;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> commands_;
  std::string refused_value_;
};

TEST_F(RefereeComponentTest, TheVerdictRecordsItsLimitsAndWhatCameLateAndALimitCannotChangeMidEpisode) {
  ASSERT_TRUE(set_param("inspection_max_m", "7").accepted()) << "between episodes a limit may change";
  status("ep-limits", sm::EPISODE_STARTING);
  // the start reaches the referee on its own topic: set_param is refused once it has (bounded)
  sm::CommandAck refused;
  for (int i = 0; i < 100; ++i) {
    refused_value_ = i % 2 ? "7" : "6.5";
    refused = set_param("inspection_max_m", refused_value_);
    if (!refused.accepted()) break;
  }
  ASSERT_FALSE(refused.accepted()) << "a limit changed while the episode was flown";
  EXPECT_NE(refused.message().find("inspection_max_m cannot change while episode ep-limits is flown or judged"), std::string::npos)
      << refused.message();
  // the value the refusal kept: 7 or 6.5, whichever the last accepted change set (7 when none was)
  const double limit_then = refused_value_ == "7" ? 6.5 : 7.0;
  // fresh truth, and an end that names a last motion whose ledger never comes
  const std::uint64_t obs = sm::bus::now_ns();
  sm::PoseTruth t;
  t.header().stamp_ns(obs + 1);
  t.surface_distance_m(2.0);
  t.collision_count(0);
  t.collision_known(true);
  ASSERT_TRUE(truth_->write(t));
  status("ep-limits", sm::EPISODE_SUCCEEDED,
         {{"terminated", true},
          {"termination_reason", "holding 2 m in front"},
          {"last_observation_stamp_ns", obs},
          {"delta_v", {{"last_command_id", 42}}}});
  auto r = results_->take_wait(10s);
  ASSERT_TRUE(r) << "no verdict";
  const json v = json::parse(r->result_json());
  ASSERT_TRUE(v.contains("limits")) << v.dump();
  EXPECT_EQ(v["limits"]["band_m"], json::array({1.0, 3.0}));
  EXPECT_DOUBLE_EQ(v["limits"]["inspection_max_m"].get<double>(), limit_then);
  EXPECT_DOUBLE_EQ(v["limits"]["truth_wait_s"].get<double>(), 0.5);
  EXPECT_GE(v["limits"]["truth_newer_than_ns"].get<std::uint64_t>(), obs);
  EXPECT_EQ(v["judged_without"]["ledger_of_last_motion"], true) << v.dump();
  EXPECT_EQ(v["judged_without"]["ledger_command_id"], 42);
  EXPECT_EQ(v["judged_without"]["fresh_truth"], false);
  EXPECT_TRUE(set_param("inspection_max_m", "8").accepted()) << "judged: the next episode may have another limit";
}

}  // namespace
