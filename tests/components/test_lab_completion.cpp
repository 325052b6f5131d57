// Motion completion on a streaming, unacknowledged robot (the lab AGV, emulated by sm-sim --flavour
// agv): its camera streams all the time and it never says a motion is done, and its clock may be
// seconds off ours. With completion=timed a motion completes on the first frame received after its
// modelled execution, on this host's clock: never a frame captured mid-motion, whatever the robot's
// clock. Real redis-server, sm-sim, gateway_redis and control over a real bus.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <mutex>

#include <nlohmann/json.hpp>

#include "spacemind/core/topics.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;

namespace {

struct Where {
  double x, y, z;
};

class LabRobot : public sm::test::BusTest {
 protected:
  // A lab session's pieces: the emulated robot with its clock offset, the gateway, and control.
  // The emulator writes its LaserScan in REP-103 like the lab's bridge; the gateway is told so as
  // lab.xml tells it (lidar_frame).
  void start(double clock_offset_s, const std::string& completion, std::vector<std::string> sim_extra = {},
             const std::string& lidar_frame = "rep103") {
    truth_ = std::make_unique<sm::bus::Reader<sm::PoseTruth>>(*world_, sm::topics::kPoseTruth, sm::bus::QosPreset::State,
                                                              std::function<void(const sm::PoseTruth&)>([this](const sm::PoseTruth& t) {
                                                                std::lock_guard<std::mutex> l(mu_);
                                                                const auto& p = t.servicer_position();
                                                                poses_[t.header().stamp_ns()] = {p.x(), p.y(), p.z()};
                                                              }));
    std::vector<std::string> sim_argv{sm::test::sim_exe(),
                                      "--redis-port",
                                      std::to_string(redis_.port()),
                                      "--flavour",
                                      "agv",
                                      "--camera",
                                      "320x240",
                                      "--publish-hz",
                                      "10",
                                      "--clock-offset-s",
                                      std::to_string(clock_offset_s),
                                      "--command-latency-s",
                                      "0.3",
                                      "--render-threads",
                                      "1"};
    for (auto& a : sim_extra) sim_argv.push_back(std::move(a));
    sim_ = std::make_unique<sm::test::Subprocess>(sim_argv);
    gw_ = sm::test::start_component(*host_, "gateway.Redis", "gateway_redis",
                                    {{"redis_port", std::to_string(redis_.port())}, {"poll_hz", "100"}, {"lidar_frame", lidar_frame}});
    control_ = sm::test::start_component(*host_, "control.Control", "control",
                                         {{"completion", completion},
                                          {"degrees_of_freedom", "3"},
                                          {"exec_latency_s", "0.5"},
                                          {"max_translation_m", "1"},
                                          {"keep_out_m", "0.5"},
                                          {"observation_timeout_s", "5"}});
    ASSERT_TRUE(gw_ && control_);
    client_ = std::make_unique<sm::bus::Client<sm::ToolRequest, sm::ToolReply>>(*world_, sm::topics::tool_backend_service("control"));
    ASSERT_TRUE(client_->wait_for_service(10s));
    ASSERT_TRUE(wait_poses(5, 30s)) << "the robot's stream\n" << sim_->output();
  }
  void TearDown() override {
    client_.reset();
    if (control_) control_->stop();
    if (gw_) gw_->stop();
    if (sim_) sim_->signal(SIGTERM), sim_->wait_exit(10s);
  }
  bool wait_poses(std::size_t n, std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      {
        std::lock_guard<std::mutex> l(mu_);
        if (poses_.size() >= n) return true;
      }
      std::this_thread::sleep_for(50ms);  // polling what the reader collected, bounded
    }
    return false;
  }
  std::map<std::uint64_t, Where> poses() {
    std::lock_guard<std::mutex> l(mu_);
    return poses_;
  }
  json call(const std::string& tool, json args) {
    sm::ToolRequest r;
    r.tool(tool);
    r.mcp_json(json{{"method", "tools/call"}, {"params", {{"name", tool}, {"arguments", args}}}}.dump());
    auto rep = client_->call(r, 30s);
    EXPECT_TRUE(rep.has_value()) << "no reply from control";
    return rep ? json::parse(rep->mcp_json()) : json();
  }
  static double moved(const Where& a, const Where& b) {
    return std::sqrt(std::pow(a.x - b.x, 2) + std::pow(a.y - b.y, 2) + std::pow(a.z - b.z, 2));
  }

  // Sends a 0.6 m forward move (2 s at 0.3 m/s, after 0.3 s of latency) and returns how far the robot
  // had gone in the frame the reply names, and how many streamed frames showed it part-way.
  std::pair<double, int> move_and_locate(json* reply) {
    const auto before = poses();
    const Where start = before.rbegin()->second;
    *reply = call("set_position", {{"dx", 0.6}, {"dy", 0}, {"dz", 0}});
    EXPECT_EQ((*reply)["isError"], false) << reply->dump();
    const std::uint64_t seen = (*reply)["structuredContent"].value("observation_stamp_ns", 0ull);
    EXPECT_TRUE(wait_poses(before.size() + 25, 20s));  // the stream goes on: the motion's end is in it
    const auto after = poses();
    int part_way = 0;
    for (const auto& [stamp, w] : after) {
      const double m = moved(start, w);
      part_way += m > 0.01 && m < 0.59;
    }
    // the pose the robot reported with that frame; the gateway polls the truth key, so when the very
    // frame's is missed, the one before it (the robot cannot have moved back)
    auto it = after.upper_bound(seen);
    EXPECT_NE(it, after.begin()) << "no pose at or before the observation " << seen;
    if (it == after.begin()) return {-1.0, part_way};
    --it;
    return {moved(start, it->second), part_way};
  }

  sm::test::RedisServer redis_;
  std::mutex mu_;
  std::map<std::uint64_t, Where> poses_;  // by the robot's stamp (its clock)
  std::unique_ptr<sm::bus::Reader<sm::PoseTruth>> truth_;
  std::unique_ptr<sm::test::Subprocess> sim_;
  std::unique_ptr<sm::Component> gw_, control_;
  std::unique_ptr<sm::bus::Client<sm::ToolRequest, sm::ToolReply>> client_;
};

class TimedCompletion : public LabRobot, public ::testing::WithParamInterface<double> {};

}  // namespace

// With the robot's clock 5 s ahead or 5 s behind, the motion completes, and on a frame that shows
// the whole move, though the stream showed the robot part-way several times before.
TEST_P(TimedCompletion, AMotionCompletesOnAFrameAfterItsEndWhateverTheRobotsClock) {
  ASSERT_NO_FATAL_FAILURE(start(GetParam(), "timed"));
  json reply;
  const auto [moved_in_observation, part_way] = move_and_locate(&reply);
  EXPECT_NEAR(moved_in_observation, 0.6, 1e-6) << "the observation shows the robot after the move: " << reply.dump();
  EXPECT_GE(part_way, 5) << "the stream showed the robot mid-motion (the frames that must not be taken)";
  EXPECT_GE(control_->counter("stale_observations_ignored"), 5u);
}

INSTANTIATE_TEST_SUITE_P(ClockOffset, TimedCompletion, ::testing::Values(5.0, -5.0), [](const auto& info) {
  return info.param > 0 ? std::string("RobotClock5sAhead") : std::string("RobotClock5sBehind");
});

// What timed completion fixes: comparing the robot's stamps with ours takes a frame of the robot
// mid-motion as the result when its clock is ahead.
TEST_F(LabRobot, StampCompletionOnASkewedStreamingRobotTakesAMidMotionFrame) {
  ASSERT_NO_FATAL_FAILURE(start(5.0, "capture_stamp"));
  json reply;
  const auto [moved_in_observation, part_way] = move_and_locate(&reply);
  EXPECT_LT(moved_in_observation, 0.59) << "the old rule's answer, for contrast";
  EXPECT_GE(part_way, 5);
}

// A planar robot refuses what it cannot do, with a reason the model can act on, and sends nothing.
TEST_F(LabRobot, APlanarRobotRefusesMotionOutOfThePlaneAndSaysWhatToSend) {
  ASSERT_NO_FATAL_FAILURE(start(0.0, "timed"));
  auto up = call("set_position", {{"dx", 0.2}, {"dy", 0}, {"dz", -0.3}});
  EXPECT_EQ(up["isError"], true);
  const std::string why = up["content"][0]["text"];
  EXPECT_NE(why.find("plane only"), std::string::npos) << why;
  EXPECT_NE(why.find("dz, dpitch and droll set to 0"), std::string::npos) << why;
  auto pitch = call("set_attitude", {{"dpitch", 5}, {"droll", 0}, {"dyaw", 10}});
  EXPECT_EQ(pitch["isError"], true);
  EXPECT_EQ(control_->counter("motions_sent"), 0u) << "nothing was sent";
  auto yaw = call("set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 8}});
  EXPECT_EQ(yaw["isError"], false) << yaw.dump();
}

// The lab's bridge writes its LaserScan in ROS's REP-103 frame (y to the left), and so does the
// emulator. The mock-up stands 1.2 m to the robot's right. Turned into the body frame by the gateway
// (lidar_frame=rep103, as lab.xml states), the keep-out refuses the move to the right, into the
// mock-up, and allows the one to the left. Passed on unchanged (the fault this test was written
// for), the keep-out checked the mirror image of the room: it allowed the move into the mock-up and
// refused the one away from it.
TEST_F(LabRobot, TheKeepOutSeesAMockUpOnTheRightOfAnRep103ScanOnTheRight) {
  // the camera (1 m ahead of the body) beside the target's centre, 1.2 m to its left
  ASSERT_NO_FATAL_FAILURE(start(0.0, "timed", {"--mockup-diameter-m", "1.0", "--start-pose", "-1,-1.2,0,0"}));
  // what the bridge wrote: the returns to the right of the robot lie at y < 0 in REP-103
  sm::redis::Client cli;
  std::string err;
  sm::redis::Options where;
  where.port = redis_.port();
  ASSERT_TRUE(cli.connect(where, &err)) << err;
  auto raw = cli.command({"GET", sm::contract::kLidarKey}, &err);
  ASSERT_TRUE(raw && raw->type == sm::redis::Reply::Type::String) << err;
  auto scan = sm::contract::parse_lidar_message(raw->str, &err);
  ASSERT_TRUE(scan && scan->xyz.size() >= 3) << err << raw->str;
  int left = 0, right = 0;
  for (std::size_t i = 0; i + 2 < scan->xyz.size(); i += 3) (scan->xyz[i + 1] > 0 ? left : right)++;
  EXPECT_GT(right, 0);
  EXPECT_EQ(left, 0) << "REP-103: the mock-up on the robot's right has y < 0";

  json into;
  for (int i = 0; i < 50; ++i) {  // until control holds a scan (bounded): without one it refuses any long move
    into = call("set_position", {{"dx", 0}, {"dy", 0.8}, {"dz", 0}});
    if (into.dump().find("no fresh LiDAR scan") == std::string::npos) break;
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_EQ(into["isError"], true) << "a move to the right, into the mock-up: " << into.dump();
  EXPECT_NE(into.dump().find("would bring the camera inside the 0.50 m keep-out"), std::string::npos) << into.dump();
  EXPECT_EQ(control_->counter("motions_sent"), 0u) << "nothing was sent";
  auto away = call("set_position", {{"dx", 0}, {"dy", -0.8}, {"dz", 0}});
  EXPECT_EQ(away["isError"], false) << "a move to the left, away from the mock-up: " << away.dump();
  EXPECT_EQ(control_->counter("motions_sent"), 1u);
}
