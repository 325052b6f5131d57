// The Redis contract's payloads, parsed and formatted by the one library that owns them
// (libs/redis): both directions round-trip, and every kind of bad payload is rejected with a
// reason that names the field (no Redis, no DDS).
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "spacemind/codec/png.hpp"
#include "spacemind/redis/contract.hpp"

namespace ct = sm::contract;
using nlohmann::json;

namespace {
std::vector<std::uint8_t> png(int w, int h) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 3, 77);
  return sm::codec::encode_png(px.data(), w, h, 3);
}
std::string rejection(const std::optional<ct::LidarMessage>& m, const std::string& err) { return m ? "accepted" : err; }
std::string with(const std::string& payload, const char* key, const json& value) {
  json j = json::parse(payload);
  j[key] = value;
  return j.dump();
}
}  // namespace

TEST(ContractImage, RoundTripsNameStampSizeAndThePngBytes) {
  const auto bytes = png(8, 6);
  auto m = ct::parse_image_message(ct::image_message("1751597219123456789.png", 1751597219123456789ull, 8, 6, bytes), nullptr);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->name, "1751597219123456789.png");
  EXPECT_EQ(m->stamp_ns, 1751597219123456789ull);
  EXPECT_EQ(m->width, 8);
  EXPECT_EQ(m->height, 6);
  EXPECT_EQ(m->png, bytes);
}

TEST(ContractImage, EveryBrokenFieldIsNamed) {
  const std::string good = ct::image_message("a.png", 5, 8, 6, png(8, 6));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{not json", "not valid JSON"},
      {"[1]", "expected a JSON object, got array"},
      {R"({"width":8,"height":6,"data":""})", "field 'timestamp' missing"},
      {R"({"timestamp":"12a","width":8,"height":6,"data":""})", "decimal ns string"},
      {R"({"timestamp":"99999999999999999999","width":8,"height":6,"data":""})", "decimal ns string"},
      {R"({"timestamp":"12","width":"eight","height":6,"data":""})", "field 'width' must be a finite number"},
      {R"({"timestamp":"12","width":8.5,"height":6,"data":""})", "integers from 1 to 16384"},
      {R"({"timestamp":"12","width":8,"height":6})", "field 'data' missing"},
      {R"({"timestamp":"12","width":8,"height":6,"data":"abc"})", "not a multiple of 4"},
      {R"({"timestamp":"12","width":8,"height":6,"data":"AAAA"})", "not a PNG file"},
      {with(good, "width", 9), "PNG is 8x6 but the message says 9x6"},
      {with(good, "name", 3), "field 'name' must be a string"},
  };
  for (const auto& [payload, reason] : cases) {
    std::string err;
    EXPECT_FALSE(ct::parse_image_message(payload, &err)) << payload.substr(0, 60);
    EXPECT_NE(err.find(reason), std::string::npos) << "expected '" << reason << "', got '" << err << "'";
  }
}

TEST(ContractLidar, RoundTripsPointsToTheMillimetreAndTheLaserScanFields) {
  ct::LidarMessage in;
  in.stamp_ns = 42;
  in.xyz = {1.23456f, -0.5f, 0.0004f};
  in.total_points = 900;
  in.has_scan_fields = true;
  in.angle_min = -3.14f, in.angle_max = 3.14f, in.angle_increment = 0.01f, in.range_min = 0.1f, in.range_max = 12.0f;
  auto m = ct::parse_lidar_message(ct::lidar_message(in), nullptr);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->stamp_ns, 42u);
  ASSERT_EQ(m->xyz.size(), 3u);
  EXPECT_FLOAT_EQ(m->xyz[0], 1.235f);
  EXPECT_FLOAT_EQ(m->xyz[2], 0.0f);
  EXPECT_EQ(m->total_points, 900u) << "the count before down-sampling, as the backend reports it";
  EXPECT_TRUE(m->has_scan_fields);
  EXPECT_FLOAT_EQ(m->range_max, 12.0f);
  auto bare = ct::parse_lidar_message(R"({"timestamp":"7","points":[1,2,3,4,5,6]})", nullptr);
  ASSERT_TRUE(bare);
  EXPECT_EQ(bare->total_points, 2u) << "without total_points: the points given";
  EXPECT_FALSE(bare->has_scan_fields);
}

// The lab bridge's LaserScan is in ROS's REP-103 frame (y left, z up); the body frame has y right
// and z down. A return 0.5 m to the left is y = +0.5 in REP-103 and y = -0.5 in the body frame, and
// the scan's angles (counter-clockwise about z up) become angles to the right.
TEST(ContractLidar, Rep103ScansAreMirroredIntoTheBodyFrameAndBack) {
  ct::LidarMessage rep;
  rep.stamp_ns = 5;
  rep.xyz = {1.0f, 0.5f, 0.0f, 2.0f, -0.25f, 0.1f};
  rep.has_scan_fields = true;
  rep.angle_min = -1.5f, rep.angle_max = 0.75f, rep.angle_increment = 0.01f;
  const auto body = ct::lidar_in_frame(rep, ct::LidarFrame::Rep103, ct::LidarFrame::Body);
  EXPECT_EQ(body.xyz, (std::vector<float>{1.0f, -0.5f, 0.0f, 2.0f, 0.25f, -0.1f}));
  EXPECT_FLOAT_EQ(body.angle_min, -0.75f);
  EXPECT_FLOAT_EQ(body.angle_max, 1.5f);
  EXPECT_FLOAT_EQ(body.angle_increment, 0.01f);
  EXPECT_EQ(ct::lidar_message(body).find("-0.0"), std::string::npos) << "a planar scan's z stays 0: " << ct::lidar_message(body);
  const auto back = ct::lidar_in_frame(body, ct::LidarFrame::Body, ct::LidarFrame::Rep103);
  EXPECT_EQ(back.xyz, rep.xyz);
  EXPECT_EQ(ct::lidar_in_frame(rep, ct::LidarFrame::Body, ct::LidarFrame::Body).xyz, rep.xyz) << "same frame: unchanged";
  EXPECT_EQ(ct::parse_lidar_frame("rep103"), ct::LidarFrame::Rep103);
  EXPECT_EQ(ct::parse_lidar_frame("body"), ct::LidarFrame::Body);
  EXPECT_FALSE(ct::parse_lidar_frame("REP103"));
  EXPECT_STREQ(ct::lidar_frame_name(ct::LidarFrame::Rep103), "rep103");
}

TEST(ContractLidar, BadPointListsAreRejected) {
  std::string err;
  EXPECT_EQ(rejection(ct::parse_lidar_message(R"({"timestamp":"7","points":[1,2]})", &err), err),
            "field 'points' has 2 numbers, not a multiple of 3");
  EXPECT_EQ(rejection(ct::parse_lidar_message(R"({"timestamp":"7","points":[1,"x",3]})", &err), err), "field 'points' holds a non-number");
  EXPECT_EQ(rejection(ct::parse_lidar_message(R"({"timestamp":"7"})", &err), err), "field 'points' missing or not an array");
  EXPECT_EQ(rejection(ct::parse_lidar_message(R"({"timestamp":"7","points":[],"range_max":"far"})", &err), err),
            "field 'range_max' must be a finite number, got \"far\"");
}

TEST(ContractPoseTruth, TheSimulatorsFieldsRoundTripRoundedAsTheReferenceRounds) {
  ct::PoseTruth t;
  t.stamp_ns = 99;
  t.relative_position = {10.12345, 0.5, -0.25};
  t.servicer_position = {-11.0004, 0, 0};
  t.servicer_orientation = ct::Quat{1, 0, 0, 0};
  t.surface_distance_m = 9.87654;
  t.collision = false;
  t.collision_count = 2;
  t.delta_v_used_mps = 0.012345;
  t.target_name = "CAPSTONE";
  auto m = ct::parse_pose_truth(ct::pose_truth_message(t), nullptr);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->stamp_ns, 99u);
  EXPECT_DOUBLE_EQ(m->relative_position.x, 10.123);
  EXPECT_DOUBLE_EQ(m->servicer_position.x, -11.0);
  EXPECT_DOUBLE_EQ(*m->surface_distance_m, 9.877);
  EXPECT_DOUBLE_EQ(*m->delta_v_used_mps, 0.0123);
  EXPECT_NEAR(m->range(), std::sqrt(10.123 * 10.123 + 0.25 + 0.0625), 1e-3);
  EXPECT_EQ(*m->collision_count, 2);
  EXPECT_EQ(m->target_name, "CAPSTONE");
}

TEST(ContractPoseTruth, OnlyTheTwoPositionsAreRequiredAndWrongTypesAreRejected) {
  auto minimal = ct::parse_pose_truth(
      R"({"timestamp":"5","relative_position":{"x":3,"y":4,"z":0},"service_spacecraft_pose":{"position":{"x":-3,"y":0,"z":0}}})", nullptr);
  ASSERT_TRUE(minimal) << "what every reference backend gives";
  EXPECT_DOUBLE_EQ(minimal->range(), 5.0) << "distance computed when absent";
  EXPECT_FALSE(minimal->surface_distance_m);
  std::string err;
  EXPECT_FALSE(ct::parse_pose_truth(R"({"timestamp":"5","relative_position":{"x":3,"y":4,"z":0}})", &err));
  EXPECT_EQ(err, "field 'service_spacecraft_pose' missing");
  EXPECT_FALSE(ct::parse_pose_truth(
      R"({"timestamp":"5","relative_position":{"x":3,"y":4},"service_spacecraft_pose":{"position":{"x":-3,"y":0,"z":0}}})", &err));
  EXPECT_EQ(err, "field 'relative_position.z' missing");
  EXPECT_FALSE(ct::parse_pose_truth(
      R"({"timestamp":"5","relative_position":{"x":3,"y":4,"z":0},"service_spacecraft_pose":{"position":{"x":-3,"y":0,"z":0}},"collision":"no"})",
      &err));
  EXPECT_EQ(err, "field 'collision' must be true or false, got \"no\"");
}

TEST(ContractCommands, PoseChangeIsStrictAboutNumbersAndDefaultsMissingAxesToZero) {
  auto c = ct::parse_pose_change(R"({"dx":1.5,"dyaw":0.1,"timestamp":"7"})", nullptr);
  ASSERT_TRUE(c);
  EXPECT_DOUBLE_EQ(c->dx, 1.5);
  EXPECT_DOUBLE_EQ(c->dy, 0.0);
  EXPECT_DOUBLE_EQ(c->dyaw, 0.1);
  std::string err;
  EXPECT_FALSE(ct::parse_pose_change(R"({"dx":"far"})", &err));
  EXPECT_EQ(err, "field 'dx' must be a finite number, got \"far\"");
  auto round = ct::parse_pose_change(ct::pose_change_message({1, 2, 3, 0.1, 0.2, 0.3, "9"}), nullptr);
  ASSERT_TRUE(round);
  EXPECT_DOUBLE_EQ(round->droll, 0.2);
  EXPECT_EQ(round->timestamp, "9");
}
