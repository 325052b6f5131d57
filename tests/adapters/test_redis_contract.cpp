// sm-sim against a real redis-server: every key and channel, field, unit and timestamp of the Redis
// contract (reference-spec §1), capture semantics per flavour, and bad input.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>

#include <regex>

#include <nlohmann/json.hpp>

#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace ct = sm::contract;

namespace {

class ContractTest : public ::testing::Test {
 protected:
  void start_sim(const std::string& flavour, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{
        sm::test::sim_exe(), "--redis-port", std::to_string(redis_.port()), "--flavour", flavour, "--camera", "vga",
        "--satellite",       "CAPSTONE"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    sim_ = std::make_unique<sm::test::Subprocess>(argv);
    ASSERT_TRUE(sim_->wait_for_output("ready:", 15s)) << sim_->output();
    std::string err;
    ASSERT_TRUE(cmd_.connect({"127.0.0.1", redis_.port()}, &err)) << err;
    ASSERT_TRUE(sub_.connect({"127.0.0.1", redis_.port()}, &err)) << err;
    ASSERT_TRUE(sub_.subscribe({ct::kImageChannel}, &err)) << err;
    // The simulator subscribes before it says ready; our subscription is confirmed above.
  }
  void publish(const char* channel, const std::string& payload) {
    std::string err;
    ASSERT_TRUE(cmd_.command({"PUBLISH", channel, payload}, &err)) << err;
  }
  std::optional<json> next_image(std::chrono::milliseconds timeout) {
    auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      std::vector<sm::redis::Message> msgs;
      std::string err;
      if (!sub_.read_messages(&msgs, 100, &err)) return std::nullopt;
      for (auto& m : msgs)
        if (m.channel == ct::kImageChannel) return json::parse(m.payload);
    }
    return std::nullopt;
  }
  json get(const std::string& key) {
    std::string err;
    auto r = cmd_.command({"GET", key}, &err);
    EXPECT_TRUE(r && r->type == sm::redis::Reply::Type::String) << key << " missing";
    return r && r->type == sm::redis::Reply::Type::String ? json::parse(r->str) : json();
  }
  static sm::codec::DecodedImage decode(const json& msg) {
    std::string err;
    auto bytes = sm::codec::base64_decode(msg.at("data").get<std::string>(), &err);
    EXPECT_TRUE(bytes) << err;
    auto img = sm::codec::decode_png(bytes->data(), bytes->size(), &err);
    EXPECT_TRUE(img) << err;
    return img ? *img : sm::codec::DecodedImage{};
  }
  static double mean(const sm::codec::DecodedImage& img) {
    double s = 0;
    for (auto p : img.pixels) s += p;
    return img.pixels.empty() ? 0 : s / img.pixels.size();
  }
  const std::string zero = R"({"dx":0,"dy":0,"dz":0,"dpitch":0,"droll":0,"dyaw":0,"timestamp":"1"})";

  sm::test::RedisServer redis_;
  std::unique_ptr<sm::test::Subprocess> sim_;
  sm::redis::Client cmd_, sub_;
};

TEST_F(ContractTest, ZeroPoseChangeTriggersACaptureWithEveryKeyAndField) {
  start_sim("airsim");
  EXPECT_FALSE(next_image(700ms)) << "airsim flavour: no capture before a command";
  publish(ct::kPoseChangeChannel, zero);
  auto msg = next_image(10s);
  ASSERT_TRUE(msg) << sim_->output();
  // image message
  ASSERT_TRUE(msg->at("timestamp").is_string());
  const std::string ts = msg->at("timestamp").get<std::string>();
  EXPECT_TRUE(std::regex_match(ts, std::regex("[0-9]{19}"))) << "decimal ns string: " << ts;
  EXPECT_EQ(msg->at("name").get<std::string>(), ts + ".png");
  EXPECT_EQ(msg->at("width").get<int>(), 640);
  EXPECT_EQ(msg->at("height").get<int>(), 480);
  auto img = decode(*msg);
  EXPECT_EQ(img.width, 640);
  EXPECT_EQ(img.height, 480);
  // the snapshot key holds the same frame
  EXPECT_EQ(get(ct::kImageKey).at("timestamp"), ts);
  // segmentation: same schema and timestamp, never published
  json seg = get(ct::kSegmentationKey);
  EXPECT_EQ(seg.at("timestamp"), ts);
  EXPECT_EQ(decode(seg).width, 640);
  // lidar: flat xyz list in metres, camera frame
  json lidar = get(ct::kLidarKey);
  EXPECT_EQ(lidar.at("timestamp"), ts);
  ASSERT_TRUE(lidar.at("points").is_array());
  EXPECT_EQ(lidar.at("points").size() % 3, 0u);
  EXPECT_LE(lidar.at("points").size(), 900u) << "at most 300 points";
  EXPECT_TRUE(lidar.at("total_points").is_number_integer());
  ASSERT_GE(lidar.at("points").size(), 3u);
  EXPECT_NEAR(lidar.at("points")[0].get<double>(), 9.8, 0.5) << "x forward, about 10 m to CAPSTONE from (-11,0,0)";
  // pose truth: both simulators' fields
  json t = get(ct::kPoseTruthKey);
  EXPECT_EQ(t.at("timestamp"), ts);
  EXPECT_NEAR(t.at("relative_position").at("x").get<double>(), 10.0, 1e-3) << "camera is 1 m ahead of the body";
  EXPECT_NEAR(t.at("distance").get<double>(), 10.0, 1e-3);
  EXPECT_DOUBLE_EQ(t.at("azimuth_deg").get<double>(), 0.0);
  const auto& sp = t.at("service_spacecraft_pose");
  EXPECT_DOUBLE_EQ(sp.at("position").at("x").get<double>(), -11.0);
  for (const char* k : {"w", "x", "y", "z"}) EXPECT_TRUE(sp.at("orientation").contains(k));
  for (const char* k : {"pitch", "roll", "yaw"}) EXPECT_TRUE(sp.at("attitude_rpy_rad").contains(k));
}

TEST_F(ContractTest, PoseChangeIsInMetresAndRadiansInTheBodyFrame) {
  start_sim("airsim");
  publish(ct::kPoseChangeChannel, R"({"dx":2.0,"dyaw":0.25,"timestamp":"5"})");  // missing fields are 0
  ASSERT_TRUE(next_image(10s));
  json t = get(ct::kPoseTruthKey);
  EXPECT_NEAR(t["service_spacecraft_pose"]["position"]["x"].get<double>(), -9.0, 1e-3);
  EXPECT_NEAR(t["service_spacecraft_pose"]["attitude_rpy_rad"]["yaw"].get<double>(), 0.25, 1e-4) << "radians";
  publish(ct::kPoseChangeChannel, R"({"dx":1.0,"timestamp":"6"})");
  ASSERT_TRUE(next_image(10s));
  t = get(ct::kPoseTruthKey);
  EXPECT_NEAR(t["service_spacecraft_pose"]["position"]["x"].get<double>(), -9.0 + std::cos(0.25), 1e-3);
  EXPECT_NEAR(t["service_spacecraft_pose"]["position"]["y"].get<double>(), std::sin(0.25), 1e-3) << "forward after a right turn";
  EXPECT_LT(t["azimuth_deg"].get<double>(), 0) << "target now left of the boresight";
}

TEST_F(ContractTest, AbsolutePoseKeepsMissingFields) {
  start_sim("airsim");
  publish(ct::kPoseChannel, R"({"x":-6.0,"yaw":0.1,"timestamp":"7"})");
  ASSERT_TRUE(next_image(10s));
  json t = get(ct::kPoseTruthKey);
  EXPECT_NEAR(t["service_spacecraft_pose"]["position"]["x"].get<double>(), -6.0, 1e-3);
  EXPECT_NEAR(t["service_spacecraft_pose"]["position"]["y"].get<double>(), 0.0, 1e-3) << "y kept";
  EXPECT_NEAR(t["service_spacecraft_pose"]["attitude_rpy_rad"]["yaw"].get<double>(), 0.1, 1e-4);
}

TEST_F(ContractTest, ExposureChangesTheNextImageWithoutACaptureOnAirsim) {
  start_sim("airsim");
  publish(ct::kPoseChangeChannel, R"({"dx":6.0,"timestamp":"1"})");  // close enough for the target to fill pixels
  auto a = next_image(10s);
  ASSERT_TRUE(a);
  publish(ct::kExposureChannel, R"({"exposure_value": 2.0})");
  EXPECT_FALSE(next_image(700ms)) << "AirSim captures on motion commands only";
  publish(ct::kPoseChangeChannel, zero);
  auto b = next_image(10s);
  ASSERT_TRUE(b);
  EXPECT_GT(mean(decode(*b)), mean(decode(*a)) * 1.3) << "+2 EV brightens the next frame";
  EXPECT_DOUBLE_EQ(get(ct::kPoseTruthKey).at("exposure_value").get<double>(), 2.0);
}

TEST_F(ContractTest, ThreejsFlavourCapturesPeriodicallyAndOnExposure) {
  start_sim("threejs", {"--publish-hz", "4"});
  auto first = next_image(5s);
  ASSERT_TRUE(first) << "periodic capture without any command";
  EXPECT_EQ(first->at("name").get<std::string>().rfind("capture_", 0), 0u);
  auto second = next_image(5s);
  ASSERT_TRUE(second);
  EXPECT_GT(std::stoull(second->at("timestamp").get<std::string>()), std::stoull(first->at("timestamp").get<std::string>()));
  publish(ct::kExposureChannel, R"({"exposure_value": 9.0})");
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 5; ++i) {
    auto m = next_image(2s);
    ASSERT_TRUE(m);
    if (get(ct::kPoseTruthKey).at("exposure_value").get<double>() == 3.0) break;  // clamped to [-3, 3]
  }
  EXPECT_EQ(get(ct::kPoseTruthKey).at("exposure_value").get<double>(), 3.0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
}

TEST_F(ContractTest, MalformedCommandsAreIgnoredAndTheSimulatorCarriesOn) {
  start_sim("airsim");
  publish(ct::kPoseChangeChannel, "not json");
  publish(ct::kPoseChangeChannel, R"({"dx":"far"})");
  publish(ct::kPoseChangeChannel, R"([1,2,3])");
  publish(ct::kExposureChannel, R"({"exposure":1})");
  EXPECT_FALSE(next_image(700ms)) << "bad commands move nothing and capture nothing";
  ASSERT_TRUE(sim_->wait_for_output("field 'dx' must be a finite number", 5s)) << sim_->output();
  publish(ct::kPoseChangeChannel, zero);
  ASSERT_TRUE(next_image(10s));
  EXPECT_NEAR(get(ct::kPoseTruthKey)["service_spacecraft_pose"]["position"]["x"].get<double>(), -11.0, 1e-6);
  EXPECT_TRUE(sim_->running());
}

// Finite but absurd commands ({"dx": 1e300} aborted sm-sim in the ray caster) are refused with a
// warning; the simulator keeps serving, and its truth log holds only what it executed.
TEST_F(ContractTest, AbsurdMotionsAndExposuresAreRefusedAndTheSimulatorKeepsServing) {
  const std::string log = sm::test::write_temp_file("contract-truth.jsonl", "");
  start_sim("airsim", {"--truth-log", log});
  publish(ct::kPoseChangeChannel, R"({"dx":1e300,"dy":0,"dz":0,"dpitch":0,"droll":0,"dyaw":0,"timestamp":"2"})");
  publish(ct::kPoseChangeChannel, R"({"dx":0,"dy":-5000,"dz":0,"dpitch":0,"droll":0,"dyaw":0,"timestamp":"3"})");
  publish(ct::kPoseChangeChannel, R"({"dx":0,"dy":0,"dz":0,"dpitch":0,"droll":0,"dyaw":100,"timestamp":"4"})");
  publish(ct::kExposureChannel, ct::exposure_message(1e9, "5"));
  EXPECT_FALSE(next_image(700ms)) << "an absurd command moves nothing and captures nothing";
  ASSERT_TRUE(sim_->wait_for_output("is not physical", 5s)) << sim_->output();
  publish(ct::kPoseChangeChannel, zero);
  ASSERT_TRUE(next_image(10s)) << "still serving:\n" << sim_->output();
  EXPECT_TRUE(sim_->running());
  EXPECT_NEAR(get(ct::kPoseTruthKey)["service_spacecraft_pose"]["position"]["x"].get<double>(), -11.0, 1e-6) << "nothing moved";
  std::ifstream in(log);
  int executed = 0, refused = 0;
  for (std::string line; std::getline(in, line);) {
    auto j = json::parse(line);
    if (j["kind"] == "refused") {
      ++refused;
      EXPECT_NE(j["why"].get<std::string>().find("not physical"), std::string::npos) << line;
      continue;
    }
    ++executed;
    for (double v : j["command"]["d"]) EXPECT_LE(std::fabs(v), 1000) << line;
  }
  EXPECT_EQ(executed, 1) << "only the zero move was executed";
  EXPECT_EQ(refused, 4) << "each refusal is in the audit trail";
}

TEST_F(ContractTest, AgvFlavourStreamsWithAPrefixAndMovesOpenLoopIn3Dof) {
  start_sim("agv", {"--key-prefix", "agv_test:", "--publish-hz", "10"});
  ASSERT_TRUE(next_image(5s)) << "continuous stream; the channel is never prefixed";
  std::string err;
  auto r = cmd_.command({"GET", "agv_test:latest_image_data"}, &err);
  ASSERT_TRUE(r && r->type == sm::redis::Reply::Type::String) << "prefixed key";
  r = cmd_.command({"EXISTS", "latest_image_data"}, &err);
  EXPECT_EQ(r->integer, 0) << "unprefixed key untouched";
  publish(ct::kPoseChangeChannel, R"({"dx":0.6,"dz":1.0,"timestamp":"1"})");
  // 0.6 m at 0.3 m/s takes 2 s (+0.2 s settle): mid-way the robot is still moving.
  double x_mid = 0, x_end = 0, z_end = 1;
  auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 4s) {
    ASSERT_TRUE(next_image(2s));
    json t = json::parse(cmd_.command({"GET", "agv_test:latest_pose_truth"}, &err)->str);
    double x = t["service_spacecraft_pose"]["position"]["x"].get<double>();
    if (std::chrono::steady_clock::now() - t0 < 1200ms) x_mid = x;
    x_end = x;
    z_end = t["service_spacecraft_pose"]["position"]["z"].get<double>();
  }
  EXPECT_GT(x_mid, -11.0 + 0.05);
  EXPECT_LT(x_mid, -11.0 + 0.55) << "the frame stream shows the motion in progress";
  EXPECT_NEAR(x_end, -10.4, 1e-6);
  EXPECT_DOUBLE_EQ(z_end, 0.0) << "dz ignored by a 3-DoF robot";
  json scan = json::parse(cmd_.command({"GET", "agv_test:latest_lidar_data"}, &err)->str);
  for (const char* k : {"angle_min", "angle_max", "angle_increment", "range_min", "range_max"}) EXPECT_TRUE(scan.contains(k)) << k;
  ASSERT_GT(scan["points"].size(), 3u) << "the planar scan sees the target ahead";
  for (std::size_t i = 2; i < scan["points"].size(); i += 3) EXPECT_EQ(scan["points"][i].get<double>(), 0.0) << "2-D scan";
}

}  // namespace

namespace {
// The contract's scene-reset extension: PUBLISH the request, BLPOP the answer.
std::optional<ct::SceneResetReply> reset_scene(sm::redis::Client& c, const std::string& id, const std::vector<std::string>& argv) {
  std::string err;
  if (!c.command({"PUBLISH", ct::kSceneResetChannel, ct::scene_reset_message({id, argv})}, &err)) return std::nullopt;
  auto r = c.command({"BLPOP", std::string(ct::kSceneResetReplyPrefix) + id, "10"}, &err);
  if (!r || r->type != sm::redis::Reply::Type::Array || r->elements.size() != 2) return std::nullopt;
  return ct::parse_scene_reset_reply(r->elements[1].str, &err);
}
}  // namespace

// Warm episodes: a scene reset rebuilds the scene from the same options as the command line (the
// target and initial condition change, the old frame's keys are gone, the next capture is stamped
// after the reset), and an option the process was started with cannot change.
TEST_F(ContractTest, ASceneResetRebuildsTheSceneFromTheOptionsAndRefusesWhatCannotChange) {
  start_sim("airsim", {"--task", "rendezvous-hold-front", "--condition", "C1"});
  publish(ct::kPoseChangeChannel, zero);
  auto before = next_image(10s);
  ASSERT_TRUE(before) << sim_->output();
  const double c1 = get(ct::kPoseTruthKey).at("distance").get<double>();
  EXPECT_EQ(get(ct::kPoseTruthKey).value("target_name", ""), "CAPSTONE");

  auto ok = reset_scene(cmd_, "t1",
                        {"sm-sim", "--redis-port", "1", "--flavour", "airsim", "--camera", "vga", "--satellite", "IBEX", "--task",
                         "rendezvous-hold-front", "--condition", "C3"});
  ASSERT_TRUE(ok) << sim_->output();
  EXPECT_TRUE(ok->ok) << ok->error;
  EXPECT_GT(ok->stamp_ns, std::stoull(before->at("timestamp").get<std::string>()));
  std::string err;
  auto gone = cmd_.command({"GET", ct::kPoseTruthKey}, &err);
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->type, sm::redis::Reply::Type::Nil) << "the last scene's truth is not the new scene's";
  publish(ct::kPoseChangeChannel, zero);
  auto after = next_image(10s);
  ASSERT_TRUE(after) << sim_->output();
  EXPECT_GT(std::stoull(after->at("timestamp").get<std::string>()), ok->stamp_ns);
  const json t = get(ct::kPoseTruthKey);
  EXPECT_EQ(t.value("target_name", ""), "IBEX");
  EXPECT_NE(t.at("distance").get<double>(), c1) << "C3 starts elsewhere than C1";

  auto refused = reset_scene(cmd_, "t2", {"--flavour", "threejs", "--camera", "vga", "--satellite", "CAPSTONE"});
  ASSERT_TRUE(refused);
  EXPECT_FALSE(refused->ok);
  EXPECT_NE(refused->error.find("--flavour cannot change"), std::string::npos) << refused->error;
  auto unknown = reset_scene(cmd_, "t3", {"--flavour", "airsim", "--camera", "vga", "--satellite", "Voyager"});
  ASSERT_TRUE(unknown);
  EXPECT_FALSE(unknown->ok);
  EXPECT_NE(unknown->error.find("unknown satellite"), std::string::npos) << unknown->error;
  // a refused reset leaves the scene as it was
  publish(ct::kPoseChangeChannel, zero);
  ASSERT_TRUE(next_image(10s));
  EXPECT_EQ(get(ct::kPoseTruthKey).value("target_name", ""), "IBEX");
  // and a malformed request is refused without an answer, the simulator serving on
  publish(ct::kSceneResetChannel, R"({"id": "../x", "argv": []})");
  publish(ct::kPoseChangeChannel, zero);
  EXPECT_TRUE(next_image(10s)) << sim_->output();
}

// A password from a file or the environment, never a command line; each refusal names its source.
TEST(RedisPassword, ComesFromAPrivateFileOrAVariableAndEachRefusalNamesItsSource) {
  std::string err;
  EXPECT_EQ(sm::redis::read_password("", "", &err), std::string()) << "neither: no password";
  const std::string file = sm::test::write_temp_file("redis.pw", "s3cret\nignored second line\n");
  ASSERT_EQ(::chmod(file.c_str(), 0644), 0);
  EXPECT_FALSE(sm::redis::read_password(file, "", &err));
  EXPECT_NE(err.find("is readable by others (chmod 600 " + file + ")"), std::string::npos) << err;
  ASSERT_EQ(::chmod(file.c_str(), 0600), 0);
  EXPECT_EQ(sm::redis::read_password(file, "", &err), std::string("s3cret"));
  EXPECT_FALSE(sm::redis::read_password(file + ".missing", "", &err));
  EXPECT_NE(err.find("cannot read the Redis password file"), std::string::npos) << err;
  ::setenv("SM_TEST_PW_SET", "from-env", 1);
  ::unsetenv("SM_TEST_PW_UNSET");
  EXPECT_EQ(sm::redis::read_password("", "SM_TEST_PW_SET", &err), std::string("from-env"));
  EXPECT_FALSE(sm::redis::read_password("", "SM_TEST_PW_UNSET", &err));
  EXPECT_NE(err.find("SM_TEST_PW_UNSET (the Redis password) is not set"), std::string::npos) << err;
  EXPECT_FALSE(sm::redis::read_password(file, "SM_TEST_PW_SET", &err));
  EXPECT_NE(err.find("not both"), std::string::npos) << err;
  EXPECT_EQ(err.find("from-env"), std::string::npos) << "an error must never show the secret";
}
