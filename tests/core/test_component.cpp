// The component framework over a real bus: lifecycle, heartbeat, built-in commands with acks.
#include <gtest/gtest.h>

#include <atomic>
#include <future>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "support/bus_test.hpp"

using namespace std::chrono_literals;

namespace {

class ComponentTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    const auto* entry = sm::Registry::instance().find("demo.FramePublisher");
    ASSERT_NE(entry, nullptr);
    sm::Params params(entry->info.params);
    ASSERT_TRUE(params.load({{"rate_hz", "20"}, {"width", "8"}, {"height", "4"}}).empty());
    component_ = entry->factory(sm::Context{host_.get(), "camera", "test_process", std::move(params), {}});
    component_->on_shutdown_requested([this] { shutdown_requested_ = true; });
    component_->start();
    ASSERT_TRUE(component_->configure());
    ASSERT_TRUE(component_->activate());
    client_ = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*world_, sm::topics::kCommandService);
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

  std::unique_ptr<sm::Component> component_;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> client_;
  std::atomic<bool> shutdown_requested_{false};
};

TEST_F(ComponentTest, PublishesHeartbeatsWithIdentityAndState) {
  sm::bus::Reader<sm::Heartbeat> hb(*world_, sm::topics::kHeartbeat, sm::bus::QosPreset::Telemetry);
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

// Warm episodes: begin_episode sets the episode's params all or none, and a fixed one (which only a
// relaunch can change) refuses the whole command, leaving every value as it was.
TEST_F(ComponentTest, BeginEpisodeSetsTheParamsAllOrNoneAndAFixedOneRefusesIt) {
  auto ok = send("camera", "begin_episode", R"({"params": {"rate_hz": "12"}, "not_before_ns": 5, "episode_id": "e1"})");
  ASSERT_TRUE(ok.has_value());
  EXPECT_TRUE(ok->accepted()) << ok->message();
  EXPECT_NE(ok->message().find("rate_hz changed"), std::string::npos) << ok->message();
  auto same = send("camera", "begin_episode", R"({"params": {"rate_hz": "12", "width": "8"}})");
  ASSERT_TRUE(same.has_value());
  EXPECT_TRUE(same->accepted()) << "an unchanged fixed param is no change: " << same->message();
  auto spelt = send("camera", "begin_episode", R"({"params": {"width": "08", "rate_hz": "12.0"}})");
  ASSERT_TRUE(spelt.has_value());
  EXPECT_TRUE(spelt->accepted()) << "the same value spelt otherwise is no change: " << spelt->message();
  EXPECT_EQ(spelt->message(), "episode begun");
  auto fixed = send("camera", "begin_episode", R"({"params": {"rate_hz": "30", "width": "16"}})");
  ASSERT_TRUE(fixed.has_value());
  EXPECT_FALSE(fixed->accepted());
  EXPECT_NE(fixed->message().find("cannot be changed while running"), std::string::npos) << fixed->message();
  auto unknown = send("camera", "begin_episode", R"({"params": {"rate_hz": "30", "colour": "red"}})");
  ASSERT_TRUE(unknown.has_value());
  EXPECT_FALSE(unknown->accepted());
  EXPECT_NE(unknown->message().find("unknown parameter 'colour'"), std::string::npos) << unknown->message();
  // neither refused command left rate_hz at 30: a begin that sets it to 12 changes nothing
  auto again = send("camera", "begin_episode", R"({"params": {"rate_hz": "12"}})");
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->accepted());
  EXPECT_EQ(again->message(), "episode begun") << "rate_hz is still 12";
  auto bad = send("camera", "begin_episode", R"({"params": [1, 2]})");
  ASSERT_TRUE(bad.has_value());
  EXPECT_FALSE(bad->accepted());
}

TEST_F(ComponentTest, ResetCountersZeroesCommandAndComponentCounters) {
  // one frame per 10 s from here: no frame lands between the reset and the check (at 20 Hz one
  // did, under ThreadSanitizer)
  auto slow = send("camera", "set_param", R"({"name": "rate_hz", "value": 0.1})");
  ASSERT_TRUE(slow.has_value() && slow->accepted());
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
  sm::bus::Reader<sm::Image> frames(*world_, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  auto img = frames.take_wait(5s);
  ASSERT_TRUE(img.has_value());
  EXPECT_EQ(img->width(), 8u);
  EXPECT_EQ(img->height(), 4u);
  EXPECT_EQ(img->data().size(), 8u * 4u * 3u);
  EXPECT_EQ(img->header().source(), "camera");
}

}  // namespace

// Ports are declared in ComponentInfo; creating one that is not declared fails configure with a
// reason, so the generated documentation cannot miss a port.
namespace sm::test {
class UndeclaredPort : public Component {
 public:
  explicit UndeclaredPort(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{"test.UndeclaredPort",
                                 "publishes a topic it does not declare",
                                 {},
                                 {PortSpec::publishes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, "declared")}};
    return i;
  }

 protected:
  void on_configure() override {
    image_ = advertise<::sm::Image>(topics::kImage);  // declared: fine
    lidar_ = advertise<::sm::Lidar>(topics::kLidar);  // not declared: refused
  }
  std::unique_ptr<bus::Writer<::sm::Image>> image_;
  std::unique_ptr<bus::Writer<::sm::Lidar>> lidar_;
};
SM_REGISTER_COMPONENT(UndeclaredPort)
}  // namespace sm::test

TEST(ComponentPorts, AnUndeclaredPortFailsConfigureAndAnUndeclaredCommandIsRejected) {
  sm::test::use_loopback_transport();
  sm::bus::Participant p({sm::test::unique_domain(), "host", ""});
  const auto* entry = sm::Registry::instance().find("test.UndeclaredPort");
  ASSERT_NE(entry, nullptr);
  auto c = entry->factory(sm::Context{&p, "x", "test", sm::Params(entry->info.params), {}});
  c->start();
  EXPECT_FALSE(c->configure()) << "advertising sm/sensor/lidar was not declared";
  EXPECT_EQ(c->counter("errors"), 1u);
  c->stop();
  EXPECT_TRUE(sm::Registry::instance().find("control.Control")->info.declares_command("reset_budget"));
  EXPECT_FALSE(sm::Registry::instance().find("control.Control")->info.declares_command("fly_home"));
}

// Commands are served from start(), before configure: a component's own command then would run on
// ports that do not exist yet (the agent's start_episode crashed it so, under load). It is refused
// until the component is active; the housekeeping commands answer at any time.
TEST(ComponentCommands, AComponentsOwnCommandIsRefusedUntilItIsActive) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  sm::bus::Participant host({domain, "host", ""}), world({domain, "world", ""});
  const auto* entry = sm::Registry::instance().find("control.Control");
  ASSERT_NE(entry, nullptr);
  sm::Params params(entry->info.params);
  ASSERT_TRUE(params.load({}).empty());  // the defaults
  auto c = entry->factory(sm::Context{&host, "control", "test", std::move(params), {}});
  c->start();
  sm::bus::Client<sm::Command, sm::CommandAck> client(world, sm::topics::kCommandService);
  ASSERT_TRUE(client.wait_for_service(10s));
  auto send = [&](const std::string& name) {
    sm::Command cmd;
    cmd.target("control");
    cmd.name(name);
    cmd.args_json("{}");
    return client.call(cmd, 5s);
  };
  auto early = send("reset_budget");
  ASSERT_TRUE(early.has_value());
  EXPECT_FALSE(early->accepted());
  EXPECT_NE(early->message().find("not active yet (unconfigured)"), std::string::npos) << early->message();
  auto noop = send("noop");
  ASSERT_TRUE(noop.has_value());
  EXPECT_TRUE(noop->accepted()) << "housekeeping answers before configure";
  ASSERT_TRUE(c->configure());
  ASSERT_TRUE(c->activate());
  auto later = send("reset_budget");
  ASSERT_TRUE(later.has_value());
  EXPECT_TRUE(later->accepted()) << later->message();
  c->stop();
}

// A subscribe_direct callback runs on the middleware thread and touches the component's own state.
// stop() must wait for one that is running and let none start after, or the component's members are
// destroyed under it (TSan saw control's lidar callback write its scan while ~Control freed it).
namespace sm::test {
class SlowDirect : public Component {
 public:
  explicit SlowDirect(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{"test.SlowDirect",
                                 "a direct lidar callback that blocks until released",
                                 {},
                                 {PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "blocks")}};
    return i;
  }
  std::promise<void> entered;
  std::shared_future<void> release;
  std::atomic<int> calls{0};
  std::atomic<bool> finished{false};

 protected:
  void on_configure() override {
    lidar_ = subscribe_direct<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar&) {
      if (calls++ == 0) entered.set_value();
      release.wait();
      finished = true;
    });
  }
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
};
SM_REGISTER_COMPONENT(SlowDirect)
}  // namespace sm::test

TEST(ComponentStop, WaitsForADirectCallbackThatIsRunningAndLetsNoneStartAfter) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  sm::bus::Participant host({domain, "host", ""}), world({domain, "world", ""});
  const auto* entry = sm::Registry::instance().find("test.SlowDirect");
  ASSERT_NE(entry, nullptr);
  auto c = entry->factory(sm::Context{&host, "slow", "test", sm::Params(entry->info.params), {}});
  auto* slow = static_cast<sm::test::SlowDirect*>(c.get());
  std::promise<void> release_p;
  slow->release = release_p.get_future().share();
  c->start();
  ASSERT_TRUE(c->configure());
  sm::bus::Writer<sm::Lidar> lidar(world, sm::topics::kLidar, sm::bus::QosPreset::State, "world");
  ASSERT_TRUE(lidar.wait_for_match(1, 10s));
  // written from another thread: a local reader's callback runs inside write() (intraprocess delivery)
  auto write = [&] {
    return std::async(std::launch::async, [&] {
      sm::Lidar l;
      return lidar.write(l);
    });
  };
  auto first = write();
  ASSERT_EQ(slow->entered.get_future().wait_for(10s), std::future_status::ready);
  auto stopped = std::async(std::launch::async, [&] {
    c->stop();
    return slow->finished.load();  // what stop() left behind when it returned
  });
  // with the callback still blocked, stop() has nothing to return on; give a wrong one time to
  stopped.wait_for(300ms);
  release_p.set_value();
  ASSERT_EQ(stopped.wait_for(10s), std::future_status::ready);
  EXPECT_TRUE(stopped.get()) << "stop() returned while a direct callback was still running";
  EXPECT_TRUE(first.get());
  EXPECT_TRUE(write().get());
  EXPECT_EQ(slow->calls.load(), 1) << "no callback starts after stop()";
  c.reset();
}
