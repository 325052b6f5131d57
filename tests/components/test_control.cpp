// control.Control over a real bus: motions complete only on a newer observation; every refusal path
// (step size, rotation, keep-out by LiDAR, budget, exposure range, bad values) sends nothing.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <thread>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"

using namespace std::chrono_literals;
using nlohmann::json;

namespace {

class ControlTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    frames_ = writer<sm::FrameNotice>(sm::topics::kFrameNotice, sm::bus::QosPreset::Telemetry);
    ledger_ = reader<sm::DeltaVLedger>(sm::topics::kDeltaVLedger, sm::bus::QosPreset::State);
    lidar_ = writer<sm::Lidar>(sm::topics::kLidar, sm::bus::QosPreset::State);
    commands_ =
        reader<sm::PoseChange>(sm::topics::kPoseChange, sm::bus::QosPreset::Command, [this](const sm::PoseChange& c) { on_command(c); });
    exposures_ = reader<sm::Exposure>(sm::topics::kExposure, sm::bus::QosPreset::Command);
    capturer_ = std::thread([this] { capture_loop(); });
    control_ = sm::test::start_component(*host_, "control.Control", "control",
                                         {{"max_translation_m", "3"},
                                          {"max_rotation_deg", "30"},
                                          {"keep_out_m", "1"},
                                          {"delta_v_budget", "5"},
                                          {"observation_timeout_s", "1"}});
    ASSERT_TRUE(control_);
    client_ = std::make_unique<sm::bus::Client<sm::ToolRequest, sm::ToolReply>>(*world_, sm::topics::tool_backend_service("control"));
    ASSERT_TRUE(client_->wait_for_service(10s));
    ASSERT_TRUE(frames_->wait_for_match(1, 10s));
    ASSERT_TRUE(commands_->wait_for_match(1, 10s));
    ASSERT_TRUE(lidar_->wait_for_match(1, 10s));
    publish_scan(sm::bus::now_ns());  // the world before the first motion
  }
  ~ControlTest() override { stop_captures(); }
  void TearDown() override {
    client_.reset();
    stop_captures();
    if (control_) control_->stop();
  }
  // The fake backend: captures after each command unless told not to (or to send a stale frame).
  void on_command(const sm::PoseChange& c) {
    {
      std::lock_guard<std::mutex> l(mu_);
      received_.push_back(c);
    }
    if (mode_ == Mode::Silent) return;
    const std::uint64_t stamp = mode_ == Mode::Stale ? c.header().stamp_ns() - 1000 : sm::bus::now_ns();
    // The capture is published from the backend's own thread, as a real gateway does: writing
    // from inside this callback (which, in one process, runs inside control's write) nests one
    // writer's locks in another's, a lock-order cycle inside Fast DDS that TSan reports.
    std::lock_guard<std::mutex> l(capture_mu_);
    captures_.push_back(stamp);
    capture_cv_.notify_one();
  }
  void capture_loop() {
    std::unique_lock<std::mutex> l(capture_mu_);
    for (;;) {
      capture_cv_.wait(l, [&] { return stop_captures_ || !captures_.empty(); });
      if (stop_captures_) return;
      const std::uint64_t stamp = captures_.front();
      captures_.pop_front();
      l.unlock();
      sm::FrameNotice f;  // what gateway_redis publishes beside each frame
      f.name("frame.png");
      f.header().stamp_ns(stamp);
      publish_scan(stamp);  // the capture's scan, as the gateway polls it
      frames_->write(f);
      l.lock();
    }
  }
  void stop_captures() {
    {
      std::lock_guard<std::mutex> l(capture_mu_);
      stop_captures_ = true;
      capture_cv_.notify_one();
    }
    if (capturer_.joinable()) capturer_.join();
  }
  // The scan of a capture: by default one return 20 m ahead (nothing near).
  void publish_scan(std::uint64_t stamp) {
    sm::Lidar l;
    {
      std::lock_guard<std::mutex> lk(mu_);
      l.xyz(scan_points_);
    }
    l.header().stamp_ns(stamp);
    lidar_->write(l);
  }
  json call(const std::string& tool, json args) {
    sm::ToolRequest r;
    r.tool(tool);
    r.mcp_json(json{{"method", "tools/call"}, {"params", {{"name", tool}, {"arguments", args}}}}.dump());
    auto rep = client_->call(r, 10s);
    EXPECT_TRUE(rep.has_value()) << "no reply from control";
    return rep ? json::parse(rep->mcp_json()) : json();
  }
  static std::string text(const json& result) { return result["content"][0]["text"].get<std::string>(); }
  void send_lidar_point(float x, float y, float z) {
    {
      std::lock_guard<std::mutex> lk(mu_);
      scan_points_ = {x, y, z};
    }
    publish_scan(sm::bus::now_ns());
  }

  std::vector<sm::PoseChange> received() {
    std::lock_guard<std::mutex> l(mu_);
    return received_;
  }
  void clear_received() {
    std::lock_guard<std::mutex> l(mu_);
    received_.clear();
  }

  enum class Mode { Capture, Silent, Stale };
  std::mutex mu_;
  std::atomic<Mode> mode_{Mode::Capture};
  std::vector<sm::PoseChange> received_;
  std::vector<float> scan_points_{20.0f, 0, 0};
  std::unique_ptr<sm::bus::Writer<sm::FrameNotice>> frames_;
  std::unique_ptr<sm::bus::Reader<sm::DeltaVLedger>> ledger_;
  std::unique_ptr<sm::bus::Writer<sm::Lidar>> lidar_;
  std::unique_ptr<sm::bus::Reader<sm::PoseChange>> commands_;
  std::unique_ptr<sm::bus::Reader<sm::Exposure>> exposures_;
  std::unique_ptr<sm::Component> control_;
  std::unique_ptr<sm::bus::Client<sm::ToolRequest, sm::ToolReply>> client_;
  std::mutex capture_mu_;
  std::condition_variable capture_cv_;
  std::deque<std::uint64_t> captures_;
  bool stop_captures_ = false;
  std::thread capturer_;  // joined by TearDown (or the destructor) before the rest goes
};

TEST_F(ControlTest, MotionCompletesOnANewerObservationWithDegreesSentAsRadians) {
  auto r = call("set_attitude", {{"dpitch", -10}, {"droll", 0}, {"dyaw", 15}});
  ASSERT_EQ(r["isError"], false) << r.dump();
  EXPECT_NE(text(r).find("Attitude change sent: dpitch=-10.000°, droll=0.000°, dyaw=15.000°"), std::string::npos);
  EXPECT_NE(text(r).find("observation received"), std::string::npos);
  auto got = received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_NEAR(got[0].dyaw(), 15 * M_PI / 180, 1e-12);
  EXPECT_NEAR(got[0].dpitch(), -10 * M_PI / 180, 1e-12);
  EXPECT_EQ(got[0].dx(), 0.0) << "attitude and position are never coupled";
  auto p = call("set_position", {{"dx", 1.5}, {"dy", 0}, {"dz", -0.2}});
  ASSERT_EQ(p["isError"], false);
  got = received();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_GT(got[1].command_id(), got[0].command_id());
}

TEST_F(ControlTest, NoObservationTimesOutWithAnAnswerTheModelCanUse) {
  mode_ = Mode::Silent;
  auto r = call("set_position", {{"dx", 0.5}, {"dy", 0}, {"dz", 0}});
  EXPECT_EQ(r["isError"], true);
  EXPECT_NE(text(r).find("effect is unknown"), std::string::npos);
  // half-way through the wait, the same command once more (a gateway may have died with it)
  auto got = received();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[1].command_id(), got[0].command_id());
  EXPECT_EQ(got[1].header().stamp_ns(), got[0].header().stamp_ns()) << "the same sample: the gateway forwards it only once";
  EXPECT_EQ(control_->counter("motions_resent"), 1u);
  EXPECT_DOUBLE_EQ(r["structuredContent"]["delta_v"]["used"].get<double>(), 0.5) << "counted once";
}

TEST_F(ControlTest, EveryRefusalSendsNothingAndSaysWhy) {
  send_lidar_point(2.0f, 0.0f, 0.0f);  // target surface 2 m ahead
  // The LiDAR sample must have reached control: a forward move that only the keep-out forbids.
  std::string keep_out;
  for (int i = 0; i < 50 && keep_out.find("keep-out") == std::string::npos; ++i) {
    keep_out = text(call("set_position", {{"dx", 1.5}, {"dy", 0}, {"dz", 0}}));
    if (keep_out.find("keep-out") == std::string::npos) {  // went through before the scan arrived: undo
      call("set_position", {{"dx", -1.5}, {"dy", 0}, {"dz", 0}});
      send_lidar_point(2.0f, 0.0f, 0.0f);
      clear_received();
    }
  }
  ASSERT_NE(keep_out.find("would bring the camera inside the 1.00 m keep-out distance of the target's surface"), std::string::npos)
      << keep_out;
  clear_received();
  const std::vector<std::pair<std::pair<std::string, json>, std::string>> refusals = {
      {{"set_position", {{"dx", 2.5}, {"dy", 2.5}, {"dz", 0}}}, "exceeds the 3.00 m limit per step"},
      {{"set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 40}}}, "a turn of 40.0 deg about one axis is over the 30.0 deg limit"},
      {{"set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 720}}}, "a turn of 720.0 deg about one axis"},
      {{"set_attitude", {{"dpitch", 25}, {"droll", 0}, {"dyaw", 25}}}, "deg in all (its axes combined), over the 30.0 deg limit"},
      {{"set_position", {{"dx", "fast"}, {"dy", 0}, {"dz", 0}}}, "argument 'dx' must be a finite number"},
      {{"set_position", {{"dx", 1}, {"dy", 0}}}, "missing required argument 'dz'"},
      {{"set_position", {{"dx", 1}, {"dy", 0}, {"dz", 0}, {"dw", 1}}}, "unknown argument 'dw'"},
      {{"set_exposure", {{"exposure_value", 5}}}, "outside -3.0..3.0 EV"},
  };
  for (const auto& [call_args, why] : refusals) {
    auto r = call(call_args.first, call_args.second);
    EXPECT_EQ(r["isError"], true) << call_args.second.dump();
    EXPECT_NE(text(r).find(why), std::string::npos) << text(r);
  }
  EXPECT_TRUE(received().empty()) << "a refused command was sent";
  // Backing away from the surface is always allowed.
  EXPECT_EQ(call("set_position", {{"dx", -1.0}, {"dy", 0}, {"dz", 0}})["isError"], false);
}

// Keep-out fails closed: with no scan since the last motion (a silent LiDAR, stress E4L), only a
// blind step goes out.
TEST_F(ControlTest, WithoutAFreshScanOnlyABlindStepIsSent) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    scan_points_.clear();  // the backend's scans now hold no return
  }
  EXPECT_EQ(call("set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 5}})["isError"], false) << "turning needs no scan";
  clear_received();
  auto r = call("set_position", {{"dx", 1.0}, {"dy", 0}, {"dz", 0}});
  EXPECT_EQ(r["isError"], true);
  EXPECT_NE(text(r).find("no fresh LiDAR scan with returns since the last move"), std::string::npos) << text(r);
  EXPECT_TRUE(received().empty()) << "the refused move was not sent";
  EXPECT_EQ(call("set_position", {{"dx", 0.2}, {"dy", 0}, {"dz", 0}})["isError"], false) << "a blind step is allowed";
  EXPECT_EQ(received().size(), 1u);
}

TEST_F(ControlTest, DeltaVBudgetIsEnforced) {
  EXPECT_EQ(call("set_position", {{"dx", 0}, {"dy", 2.5}, {"dz", 0}})["isError"], false);
  EXPECT_EQ(call("set_position", {{"dx", 0}, {"dy", -2.0}, {"dz", 0}})["isError"], false);
  auto r = call("set_position", {{"dx", 0}, {"dy", 1.0}, {"dz", 0}});
  EXPECT_EQ(r["isError"], true);
  EXPECT_NE(text(r).find("would exceed the delta-v budget (4.50 of 5.00 m used)"), std::string::npos) << text(r);
  EXPECT_EQ(received().size(), 2u);
}

// The one delta-v figure: every motion reply carries control's ledger (Euclidean per executed
// translation, rotations free), and the ledger topic says the same; an unobserved motion counts.
TEST_F(ControlTest, EveryMotionReplyAndTheLedgerTopicCarryTheSameLedger) {
  auto a = call("set_position", {{"dx", 0.6}, {"dy", 0.8}, {"dz", 0}});  // 1.0 m (L1 would say 1.4)
  ASSERT_EQ(a["isError"], false) << a.dump();
  EXPECT_DOUBLE_EQ(a["structuredContent"]["delta_v"]["used"].get<double>(), 1.0);
  EXPECT_EQ(a["structuredContent"]["delta_v"]["unit"], "m");
  EXPECT_EQ(a["structuredContent"]["delta_v"]["last_command_id"], a["structuredContent"]["command_id"]);
  auto b = call("set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 10}});
  EXPECT_DOUBLE_EQ(b["structuredContent"]["delta_v"]["used"].get<double>(), 1.0) << "a rotation costs no delta-v";
  mode_ = Mode::Silent;
  auto c = call("set_position", {{"dx", 0}, {"dy", 0}, {"dz", 2.0}});
  EXPECT_EQ(c["isError"], true) << "no observation";
  EXPECT_DOUBLE_EQ(c["structuredContent"]["delta_v"]["used"].get<double>(), 3.0) << "a motion sent but never observed still counts";
  std::optional<sm::DeltaVLedger> last;
  for (int i = 0; i < 50 && !(last && last->last_command_id() == c["structuredContent"]["command_id"].get<std::uint64_t>()); ++i)
    if (auto l = ledger_->take_wait(100ms)) last = l;
  ASSERT_TRUE(last) << "no ledger on " << sm::topics::kDeltaVLedger;
  EXPECT_DOUBLE_EQ(last->used(), 3.0);
  EXPECT_EQ(last->unit(), "m");
  EXPECT_EQ(last->motions(), 3u);
  EXPECT_DOUBLE_EQ(last->budget(), 5.0);
}

// The exposure loop (issue 25 item 3): a backend that captures on command takes no picture for an
// exposure change, so control asks for one with a zero motion after it, and set_exposure returns
// with that frame, as a motion does: the model's next look is at the new exposure.
TEST_F(ControlTest, ExposureIsPublishedWithinRangeAndReturnsWithAFrameTakenAfterIt) {
  clear_received();
  const std::uint64_t before = sm::bus::now_ns();
  auto r = call("set_exposure", {{"exposure_value", -1.5}});
  ASSERT_EQ(r["isError"], false) << r.dump();
  auto e = exposures_->take_wait(5s);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->exposure_ev(), -1.5);
  const auto got = received();
  ASSERT_EQ(got.size(), 1u) << "one capture request";
  for (double v : {got[0].dx(), got[0].dy(), got[0].dz(), got[0].dpitch(), got[0].droll(), got[0].dyaw()}) EXPECT_EQ(v, 0.0);
  EXPECT_GT(got[0].command_id(), e->command_id()) << "asked for after the exposure was sent";
  const json st = r["structuredContent"];
  EXPECT_TRUE(st.value("completed", false)) << st.dump();
  EXPECT_GT(st.value("observation_stamp_ns", 0ull), before) << "the frame came after the exposure";
  EXPECT_NE(r["content"][0]["text"].get<std::string>().find("a frame was taken to show it"), std::string::npos) << r.dump();
  EXPECT_DOUBLE_EQ(st["delta_v"]["used"].get<double>(), 0.0) << "a capture request costs nothing";
}

TEST_F(ControlTest, ToolsListDescribesFramesAndUnits) {
  sm::ToolRequest r;
  r.mcp_json(R"({"method":"tools/list"})");
  auto rep = client_->call(r, 5s);
  ASSERT_TRUE(rep);
  json list = json::parse(rep->mcp_json());
  ASSERT_EQ(list["tools"].size(), 3u);
  for (const auto& t : list["tools"]) {
    EXPECT_TRUE(t.contains("inputSchema"));
    EXPECT_GT(t["description"].get<std::string>().size(), 80u) << t["name"];
  }
}

}  // namespace

// The operator in the loop, as wiring: the commands (approve_motion, deny_motion, estop,
// reset_estop) reach control's motion lifecycle, and its decisions reach the MotionApproval and
// MotionStop topics and the model's reply. Every path of the lifecycle itself (timeouts, the
// e-stop mid-motion or while waiting, resends, a new episode) is tested synchronously, event in
// and outputs out, in test_motion_lifecycle.cpp.
class ControlOperatorTest : public ControlTest {
 protected:
  void SetUp() override {
    ControlTest::SetUp();
    approvals_ = reader<sm::MotionApproval>(sm::topics::kMotionApproval, sm::bus::QosPreset::Record, [this](const sm::MotionApproval& a) {
      std::lock_guard<std::mutex> l(op_mu_);
      approvals_seen_.push_back(a);
      op_cv_.notify_all();
    });
    stops_ = reader<sm::MotionStop>(sm::topics::kMotionStop, sm::bus::QosPreset::State, [this](const sm::MotionStop& s) {
      std::lock_guard<std::mutex> l(op_mu_);
      stops_seen_.push_back(s);
      op_cv_.notify_all();
    });
    commands_client_ = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*world_, sm::topics::kCommandService);
    ASSERT_TRUE(commands_client_->wait_for_service(10s));
    ASSERT_TRUE(approvals_->wait_for_match(1, 10s));
    ASSERT_TRUE(stops_->wait_for_match(1, 10s));
  }
  void TearDown() override {
    for (auto& t : calls_) t.join();
    ControlTest::TearDown();
  }
  sm::CommandAck command(const std::string& name, const json& args) {
    sm::Command c;
    c.target("control");
    c.name(name);
    c.args_json(args.dump());
    auto ack = commands_client_->call(c, 10s);
    EXPECT_TRUE(ack.has_value()) << name;
    return ack ? *ack : sm::CommandAck{};
  }
  // A tool call on a thread of its own (it blocks until the operator decides); its result lands in *out.
  void call_async(const std::string& tool, json args, json* out) {
    calls_.emplace_back([this, tool, args, out] { *out = call(tool, args); });
  }
  // The latest approval record in this state (of a motion other than other_than), within 10 s.
  std::optional<sm::MotionApproval> wait_approval(const std::string& state, std::uint64_t other_than = 0) {
    std::unique_lock<std::mutex> l(op_mu_);
    std::optional<sm::MotionApproval> got;
    op_cv_.wait_for(l, 10s, [&] {
      for (const auto& a : approvals_seen_)
        if (a.state() == state && (other_than == 0 || a.command_id() != other_than)) got = a;
      return got.has_value();
    });
    return got;
  }
  std::optional<sm::MotionStop> wait_stop(bool engaged) {
    std::unique_lock<std::mutex> l(op_mu_);
    std::optional<sm::MotionStop> got;
    op_cv_.wait_for(l, 10s, [&] {
      for (const auto& s : stops_seen_)
        if (s.engaged() == engaged && (engaged || s.engagements() > 0)) got = s;
      return got.has_value();
    });
    return got;
  }
  std::mutex op_mu_;
  std::condition_variable op_cv_;
  std::vector<sm::MotionApproval> approvals_seen_;
  std::vector<sm::MotionStop> stops_seen_;
  std::unique_ptr<sm::bus::Reader<sm::MotionApproval>> approvals_;
  std::unique_ptr<sm::bus::Reader<sm::MotionStop>> stops_;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> commands_client_;
  std::vector<std::thread> calls_;
};

TEST_F(ControlOperatorTest, ApproveAndDenyCommandsReachTheWaitingMotionAndItsTopic) {
  ASSERT_EQ(command("set_param", {{"name", "approval"}, {"value", "each"}}).accepted(), true);
  json result;
  call_async("set_position", {{"dx", 0.5}, {"dy", 0}, {"dz", 0}}, &result);
  auto pending = wait_approval("pending");
  ASSERT_TRUE(pending) << "the motion was not shown as waiting";
  EXPECT_EQ(pending->summary(), "dx +0.500 m");
  EXPECT_TRUE(received().empty()) << "nothing reaches the backend before the approval";
  EXPECT_FALSE(command("approve_motion", {{"command_id", pending->command_id() + 7}}).accepted()) << "another id is not the waiting motion";
  auto ack = command("approve_motion", {{"command_id", pending->command_id()}});
  EXPECT_TRUE(ack.accepted()) << ack.message();
  calls_.back().join(), calls_.pop_back();
  EXPECT_EQ(result["isError"], false) << result.dump();
  EXPECT_NE(text(result).find("approved by world"), std::string::npos) << text(result);
  ASSERT_EQ(received().size(), 1u);
  EXPECT_EQ(received()[0].command_id(), pending->command_id());
  auto decided = wait_approval("approved");
  ASSERT_TRUE(decided);
  EXPECT_EQ(decided->decided_by(), "world") << "the requester: the operator's participant";

  clear_received();
  call_async("set_position", {{"dx", 0.5}, {"dy", 0}, {"dz", 0}}, &result);
  const auto second = wait_approval("pending", pending->command_id());
  ASSERT_TRUE(second) << "the second motion was not shown as waiting";
  EXPECT_FALSE(command("deny_motion", {{"command_id", second->command_id()}}).accepted()) << "a denial needs a reason";
  EXPECT_TRUE(command("deny_motion", {{"command_id", second->command_id()}, {"reason", "the arm is in the way"}}).accepted());
  calls_.back().join(), calls_.pop_back();
  EXPECT_EQ(result["isError"], true);
  EXPECT_NE(text(result).find("Denied by the operator: the arm is in the way"), std::string::npos) << text(result);
  EXPECT_TRUE(received().empty());
  EXPECT_EQ(control_->counter("denials"), 1u);
}

TEST_F(ControlOperatorTest, TheEstopCommandPublishesTheStopRefusesMotionAndResetReleasesIt) {
  auto ack = command("estop", {{"reason", "hand on the robot"}});
  EXPECT_TRUE(ack.accepted()) << ack.message();
  auto stop = wait_stop(true);
  ASSERT_TRUE(stop) << "no MotionStop engaged";
  EXPECT_NE(stop->reason().find("hand on the robot (world)"), std::string::npos) << stop->reason();
  auto refused = call("set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 5}});
  EXPECT_EQ(refused["isError"], true);
  EXPECT_NE(text(refused).find("emergency stop is engaged"), std::string::npos) << text(refused);
  EXPECT_TRUE(received().empty());
  EXPECT_TRUE(command("reset_estop", json::object()).accepted());
  ASSERT_TRUE(wait_stop(false));
  EXPECT_EQ(call("set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 5}})["isError"], false) << "released: motion again";
  EXPECT_EQ(received().size(), 1u);
}

namespace {
class ControlProtocolTest : public sm::test::BusTest {};
}  // namespace

// Protocol row "motion_envelope": protocol=paper flies the reference's envelope (none), so control
// configures it only on a backend marked as a simulator, with capture_stamp completion and no
// operator; a robot, a streaming backend, an operator or an unmarked external backend is refused at
// configure, with the reason in the configure_failed event (fails closed).
TEST_F(ControlProtocolTest, ThePapersEnvelopeIsRefusedOnAnythingThatMayBeARobot) {
  auto events = reader<sm::Event>(sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
  const auto* entry = sm::Registry::instance().find("control.Control");
  ASSERT_TRUE(entry);
  auto configured = [&](std::map<std::string, std::string> params, std::string* why) {
    sm::Params p(entry->info.params);
    EXPECT_TRUE(p.load(params).empty());
    auto c = entry->factory(sm::Context{host_.get(), "control", "test", std::move(p), {}});
    c->start();
    EXPECT_TRUE(events->wait_for_match(1, 10s));
    const bool ok = c->configure();
    for (int i = 0; i < 100 && !ok && why->empty(); ++i)
      if (auto e = events->take_wait(100ms); e && e->id() == "configure_failed") *why = e->message();
    c->stop();
    return ok;
  };
  std::string why;
  EXPECT_TRUE(configured({{"protocol", "paper"}, {"backend_simulated", "true"}}, &why)) << why;
  for (const auto& [params, says] : std::vector<std::pair<std::map<std::string, std::string>, std::string>>{
           {{{"protocol", "paper"}}, "backend_simulated is false"},
           {{{"protocol", "paper"}, {"backend_simulated", "true"}, {"completion", "timed"}}, "completion=timed"},
           {{{"protocol", "paper"}, {"backend_simulated", "true"}, {"approval", "each"}}, "approval=each"}}) {
    why.clear();
    EXPECT_FALSE(configured(params, &why)) << says;
    EXPECT_NE(why.find("protocol=paper flies the reference's motion envelope"), std::string::npos) << why;
    EXPECT_NE(why.find(says), std::string::npos) << why;
  }
  EXPECT_TRUE(configured({{"completion", "timed"}}, &why)) << "ours configures anywhere";
}
