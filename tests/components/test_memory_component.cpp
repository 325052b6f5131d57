// memory.Memory on a real bus with summary=llm, calling a scripted OpenAI-compatible endpoint over
// real HTTP: older steps are condensed by the model the deployment names, and a warm episode that
// changes the endpoint (here model_id) is summarized by the new one.
#include <gtest/gtest.h>

#include <thread>

#include "scripted_model.hpp"
#include "spacemind/core/topics.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"

using namespace std::chrono_literals;

namespace {

class MemoryComponent : public sm::test::BusTest {
 protected:
  // Records steps 1..n of an episode, asks for the context through step n, and returns the model
  // named by the summary call that context asked for (empty when none came within the bound).
  std::string summarized_by(const std::string& episode, std::uint32_t n) {
    const std::size_t before = server_.requests();
    for (std::uint32_t s = 1; s <= n; ++s) {
      sm::StepRecord r;
      r.episode_id(episode);
      r.step(s);
      r.tool("set_position");
      r.arguments_json(R"({"dx":1,"dy":0,"dz":0})");
      r.result_text("Position change sent");
      r.tool_ok(true);
      r.range_m(10.0 - s);
      steps_->write(r);
    }
    sm::MemoryRequest req;
    req.episode_id(episode);
    req.through_step(n);
    auto ctx = memory_client_->call(req, 10s);
    EXPECT_TRUE(ctx && ctx->complete()) << "the context through step " << n;
    for (int i = 0; i < 100 && server_.requests() == before; ++i) std::this_thread::sleep_for(50ms);  // the worker's call, bounded
    return server_.requests() > before ? server_.request(before).value("model", std::string()) : std::string();
  }

  void SetUp() override {
    BusTest::SetUp();
    server_.set_fallback({200, sm::test::completion("Moved forward 1 m per step; range fell from 9 to 5 m."), {}, 0});
    memory_ = sm::test::start_component(
        *host_, "memory.Memory", "memory",
        {{"summary", "llm"}, {"memory_steps", "1"}, {"base_url", server_.base_url()}, {"model_id", "served-a"}, {"model_attempts", "1"}});
    ASSERT_TRUE(memory_);
    steps_ = std::make_unique<sm::bus::Writer<sm::StepRecord>>(*world_, sm::topics::kStepRecord, sm::bus::QosPreset::Record);
    memory_client_ = std::make_unique<sm::bus::Client<sm::MemoryRequest, sm::MemoryContext>>(*world_, sm::topics::kMemoryService);
    commands_ = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*world_, sm::topics::kCommandService);
    ASSERT_TRUE(steps_->wait_for_match(1, 10s));
    ASSERT_TRUE(memory_client_->wait_for_service(10s));
    ASSERT_TRUE(commands_->wait_for_service(10s));
  }
  void TearDown() override {
    if (memory_) memory_->stop();
  }

  sm::test::ScriptedModel server_;
  std::unique_ptr<sm::Component> memory_;
  std::unique_ptr<sm::bus::Writer<sm::StepRecord>> steps_;
  std::unique_ptr<sm::bus::Client<sm::MemoryRequest, sm::MemoryContext>> memory_client_;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> commands_;
};

}  // namespace

// The client was built once, at configure: a warm episode's new model_id (or model, base_url, ...)
// reached the params but not the summary calls, which still named the first episode's model.
TEST_F(MemoryComponent, AWarmEpisodeThatChangesModelIdIsSummarizedByTheNewModel) {
  EXPECT_EQ(summarized_by("ep-1", 6), "served-a");
  sm::Command begin;
  begin.target("memory");
  begin.name("begin_episode");
  begin.args_json(R"({"params": {"model_id": "served-b"}, "episode_id": "ep-2"})");
  auto ack = commands_->call(begin, 10s);
  ASSERT_TRUE(ack.has_value());
  ASSERT_TRUE(ack->accepted()) << ack->message();
  EXPECT_EQ(summarized_by("ep-2", 6), "served-b");
}
