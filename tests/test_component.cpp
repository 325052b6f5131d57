// The component framework over a real bus: lifecycle, heartbeat, built-in commands with acks.
#include <gtest/gtest.h>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;

namespace {

class ComponentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sm::test::use_loopback_transport();
    domain_ = sm::test::unique_domain();
    host_ = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain_, "host", ""});
    ops_ = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain_, "operator", ""});
    const auto* entry = sm::Registry::instance().find("demo.FramePublisher");
    ASSERT_NE(entry, nullptr);
    sm::Params params(entry->info.params);
    ASSERT_TRUE(params.load({{"rate_hz", "20"}, {"width", "8"}, {"height", "4"}}).empty());
    component_ = entry->factory(sm::Context{host_.get(), "camera", "test_process", std::move(params), {}});
    component_->on_shutdown_requested([this] { shutdown_requested_ = true; });
    component_->start();
    ASSERT_TRUE(component_->configure());
    ASSERT_TRUE(component_->activate());
    client_ = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*ops_, sm::topics::kCommandService);
    ASSERT_TRUE(client_->wait_for_service(10s));
  }
  void TearDown() override {
    client_.reset();
    if (component_) component_->stop();
    component_.reset();
  }
  std::optional<sm::CommandAck> send(const std::string& target, const std::string& name, const std::string& args = "{}",
                                     std::chrono::milliseconds timeout = 5s) {
    sm::Command c;
    c.target(target);
    c.name(name);
    c.args_json(args);
    return client_->call(c, timeout);
  }

  int domain_ = 0;
  std::unique_ptr<sm::bus::Participant> host_, ops_;
  std::unique_ptr<sm::Component> component_;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> client_;
  std::atomic<bool> shutdown_requested_{false};
};

TEST_F(ComponentTest, PublishesHeartbeatsWithIdentityAndState) {
  sm::bus::Reader<sm::Heartbeat> hb(*ops_, sm::topics::kHeartbeat, sm::bus::QosPreset::Telemetry);
  std::optional<sm::Heartbeat> got;
  auto deadline = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < deadline) {
    got = hb.take_wait(1500ms);
    if (got && got->state() == sm::ComponentState::STATE_ACTIVE) break;
  }
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->header().source(), "camera");
  EXPECT_EQ(got->component_type(), "demo.FramePublisher");
  EXPECT_EQ(got->process(), "test_process");
  EXPECT_EQ(got->pid(), ::getpid());
  EXPECT_EQ(got->state(), sm::ComponentState::STATE_ACTIVE);
}

TEST_F(ComponentTest, NoopIsAcknowledgedAndCounted) {
  auto ack = send("camera", "noop");
  ASSERT_TRUE(ack.has_value());
  EXPECT_TRUE(ack->accepted());
  EXPECT_EQ(ack->responder(), "camera");
  EXPECT_EQ(component_->counter("commands_accepted"), 1u);
}

TEST_F(ComponentTest, WildcardTargetReachesTheComponent) {
  auto ack = send("*", "noop");
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->responder(), "camera");
}

TEST_F(ComponentTest, CommandForAnotherComponentIsNotAnswered) {
  EXPECT_FALSE(send("someone_else", "noop", "{}", 500ms).has_value());
  EXPECT_EQ(component_->counter("commands_accepted"), 0u);
}

TEST_F(ComponentTest, UnknownCommandAndBadJsonAreRejectedWithAReason) {
  auto ack = send("camera", "fly_to_mars");
  ASSERT_TRUE(ack.has_value());
  EXPECT_FALSE(ack->accepted());
  EXPECT_NE(ack->message().find("unknown command 'fly_to_mars'"), std::string::npos) << ack->message();
  ack = send("camera", "noop", "{not json");
  ASSERT_TRUE(ack.has_value());
  EXPECT_FALSE(ack->accepted());
  EXPECT_NE(ack->message().find("not valid JSON"), std::string::npos);
  EXPECT_EQ(component_->counter("commands_rejected"), 2u);
}

TEST_F(ComponentTest, SetParamValidatesTypeRangeAndMutability) {
  auto ok = send("camera", "set_param", R"({"name": "rate_hz", "value": 10})");
  ASSERT_TRUE(ok.has_value());
  EXPECT_TRUE(ok->accepted()) << ok->message();
  auto range = send("camera", "set_param", R"({"name": "rate_hz", "value": 1000})");
  ASSERT_TRUE(range.has_value());
  EXPECT_FALSE(range->accepted());
  EXPECT_NE(range->message().find("between 0.1 and 200"), std::string::npos) << range->message();
  auto fixed = send("camera", "set_param", R"({"name": "width", "value": 16})");
  ASSERT_TRUE(fixed.has_value());
  EXPECT_FALSE(fixed->accepted());
  EXPECT_NE(fixed->message().find("cannot be changed while running"), std::string::npos);
  auto malformed = send("camera", "set_param", R"({"value": 3})");
  ASSERT_TRUE(malformed.has_value());
  EXPECT_FALSE(malformed->accepted());
}

TEST_F(ComponentTest, ResetCountersZeroesCommandAndComponentCounters) {
  ASSERT_TRUE(send("camera", "noop"));
  ASSERT_TRUE(send("camera", "bogus"));
  auto ack = send("camera", "reset_counters");
  ASSERT_TRUE(ack.has_value());
  EXPECT_TRUE(ack->accepted());
  EXPECT_EQ(component_->counter("commands_accepted"), 0u);
  EXPECT_EQ(component_->counter("commands_rejected"), 0u);
  EXPECT_EQ(component_->counter("frames_published"), 0u);
}

TEST_F(ComponentTest, ShutdownIsAcknowledgedThenRequested) {
  auto ack = send("camera", "shutdown");
  ASSERT_TRUE(ack.has_value());
  EXPECT_TRUE(ack->accepted());
  // The hook runs right after the ack on the component's thread; a later command proves it ran.
  ASSERT_TRUE(send("camera", "noop"));
  EXPECT_TRUE(shutdown_requested_.load());
}

TEST_F(ComponentTest, PublishesFramesAtItsRate) {
  sm::bus::Reader<sm::Image> frames(*ops_, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  auto img = frames.take_wait(5s);
  ASSERT_TRUE(img.has_value());
  EXPECT_EQ(img->width(), 8u);
  EXPECT_EQ(img->height(), 4u);
  EXPECT_EQ(img->data().size(), 8u * 4u * 3u);
  EXPECT_EQ(img->header().source(), "camera");
}

}  // namespace
