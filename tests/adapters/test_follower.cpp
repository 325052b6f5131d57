// The ground follower (Cyclone DDS) of an episode flown on Fast DDS: it must see the whole episode
// however late it joins, since a cold start can discover the referee before the agent.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/ground/episode_follower.hpp"
#include "support/bus_test.hpp"

using namespace std::chrono_literals;

namespace {

class FollowerTest : public sm::test::BusTest {};

}  // namespace

// A follower that joins after the episode ended still gets the route (from the last status: the
// writer keeps only that one), every step in full and the verdict.
TEST_F(FollowerTest, AFollowerThatJoinsAfterTheEndStillSeesTheRouteEveryStepAndTheVerdict) {
  sm::bus::Writer<sm::StepRecord> steps(*world_, sm::topics::kStepRecord, sm::bus::QosPreset::Record);
  sm::bus::Writer<sm::EpisodeStatus> status(*world_, sm::topics::kEpisodeStatus, sm::bus::QosPreset::State);
  sm::bus::Writer<sm::EpisodeResult> result(*world_, sm::topics::kEpisodeResult, sm::bus::QosPreset::Result);
  const nlohmann::json summary = {{"route", {{"task_skill", "task-rendezvous"}, {"helper_skills", {"distance-strategy"}}}},
                                  {"tool_profile", "hybrid_nav"},
                                  {"model", "standin"}};
  for (auto state : {sm::EPISODE_STARTING, sm::EPISODE_RUNNING, sm::EPISODE_SUCCEEDED}) {
    sm::EpisodeStatus s;
    s.episode_id("ep-late");
    s.state(state);
    s.summary_json(summary.dump());
    ASSERT_TRUE(status.write(s));
  }
  for (unsigned i = 1; i <= 40; ++i) {
    sm::StepRecord r;
    r.episode_id("ep-late");
    r.step(i);
    r.tool("set_position");
    ASSERT_TRUE(steps.write(r));
  }
  sm::EpisodeResult v;
  v.episode_id("ep-late");
  v.success(true);
  v.steps(40);
  ASSERT_TRUE(result.write(v));

  std::vector<std::string> starts;
  std::vector<unsigned> seen;
  sm::ground::EpisodeFollower::Callbacks cb;
  cb.on_start = [&](const std::string& s) { starts.push_back(s); };
  cb.on_step = [&](const sm::ground::FollowedStep& s) { seen.push_back(s.step); };
  sm::ground::EpisodeFollower follower(domain_, "ep-late", cb);
  std::optional<sm::ground::FollowedVerdict> verdict;
  const auto until = std::chrono::steady_clock::now() + 15s;
  while (std::chrono::steady_clock::now() < until && (!verdict || seen.size() < 40 || starts.empty())) {
    auto r = follower.poll(100ms);
    if (r) verdict = r;
  }
  ASSERT_TRUE(verdict) << "no verdict";
  EXPECT_TRUE(verdict->success);
  ASSERT_FALSE(starts.empty()) << "no route: only the last status is kept, and it was not used";
  EXPECT_EQ(nlohmann::json::parse(starts.front())["route"]["task_skill"], "task-rendezvous");
  ASSERT_EQ(seen.size(), 40u) << "every step, though the follower joined after them";
  for (unsigned i = 0; i < 40; ++i) EXPECT_EQ(seen[i], i + 1);
}
