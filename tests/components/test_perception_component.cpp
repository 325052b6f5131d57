// perception.Perception over a real bus, fed with simulator frames as gateway_redis publishes them.
#include <gtest/gtest.h>

#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/sim/simulator.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"

using namespace std::chrono_literals;
using nlohmann::json;

namespace {

class PerceptionComponentTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    img_w_ = writer<sm::Image>(sm::topics::kImage, sm::bus::QosPreset::BulkImage);
    seg_w_ = writer<sm::Segmentation>(sm::topics::kSegmentation, sm::bus::QosPreset::BulkImage);
    lidar_w_ = writer<sm::Lidar>(sm::topics::kLidar, sm::bus::QosPreset::State);
    estimates_ = reader<sm::TargetEstimate>(sm::topics::kTargetEstimate, sm::bus::QosPreset::Sensor);
    comp_ = sm::test::start_component(*host_, "perception.Perception", "perception");
    ASSERT_TRUE(comp_);
    client_ = std::make_unique<sm::bus::Client<sm::ToolRequest, sm::ToolReply>>(*world_, sm::topics::tool_backend_service("perception"));
    ASSERT_TRUE(client_->wait_for_service(10s));
    ASSERT_TRUE(img_w_->wait_for_match(1, 10s));
    ASSERT_TRUE(seg_w_->wait_for_match(1, 10s));
    ASSERT_TRUE(lidar_w_->wait_for_match(1, 10s));
  }
  void TearDown() override {
    client_.reset();
    comp_->stop();
  }
  // One simulator capture published as the gateway would: PNG images, the LiDAR scan.
  void publish_frame(double x) {
    static const auto models = sm::sim::load_satellites(sm::sim::default_satellites_file());
    sm::sim::SimConfig cfg;
    cfg.initial.position = sm::sim::Vec3(x, 0, 0);
    sm::sim::Simulator s(*sm::sim::find_model(models, "CAPSTONE"), cfg);
    auto c = s.capture(sm::bus::now_ns());
    truth_surface_ = c.pose_truth.surface_distance_m.value_or(0);
    sm::Lidar l;
    l.xyz(c.lidar.xyz);
    l.header().stamp_ns(c.stamp_ns);
    ASSERT_TRUE(lidar_w_->write(l));
    sm::Segmentation seg;
    seg.header().stamp_ns(c.stamp_ns);
    seg.encoding("png");
    seg.width(1024), seg.height(1024);
    seg.data(sm::codec::encode_png(c.segmentation.pixels.data(), 1024, 1024, 3));
    ASSERT_TRUE(seg_w_->write(seg));
    sm::Image img;
    img.header().stamp_ns(c.stamp_ns);
    img.name("frame.png");
    img.encoding("png");
    img.width(1024), img.height(1024);
    img.data(sm::codec::encode_png(c.rgb.pixels.data(), 1024, 1024, 3));
    ASSERT_TRUE(img_w_->write(img));
    stamp_ = c.stamp_ns;
  }
  json call(const std::string& tool, json args = json::object()) {
    sm::ToolRequest r;
    r.mcp_json(json{{"method", "tools/call"}, {"params", {{"name", tool}, {"arguments", args}}}}.dump());
    auto rep = client_->call(r, 10s);
    EXPECT_TRUE(rep.has_value());
    return rep ? json::parse(rep->mcp_json()) : json();
  }
  // The estimate for our frame proves the frame has been taken in.
  std::optional<sm::TargetEstimate> await_estimate() {
    auto deadline = std::chrono::steady_clock::now() + 10s;
    while (std::chrono::steady_clock::now() < deadline) {
      auto e = estimates_->take_wait(200ms);
      if (e && e->header().stamp_ns() == stamp_) return e;
    }
    return std::nullopt;
  }

  std::uint64_t stamp_ = 0;
  double truth_surface_ = 0;
  std::unique_ptr<sm::bus::Writer<sm::Image>> img_w_;
  std::unique_ptr<sm::bus::Writer<sm::Segmentation>> seg_w_;
  std::unique_ptr<sm::bus::Writer<sm::Lidar>> lidar_w_;
  std::unique_ptr<sm::bus::Reader<sm::TargetEstimate>> estimates_;
  std::unique_ptr<sm::Component> comp_;
  std::unique_ptr<sm::bus::Client<sm::ToolRequest, sm::ToolReply>> client_;
};

TEST_F(PerceptionComponentTest, ToolsAnswerBeforeAnyFrameWithAClearError) {
  auto r = call("image_bright");
  EXPECT_EQ(r["isError"], true);
  EXPECT_NE(r["content"][0]["text"].get<std::string>().find("no image received yet"), std::string::npos);
}

TEST_F(PerceptionComponentTest, ToolsWorkOnTheLatestFrameAndReturnMcpImageContent) {
  publish_frame(-6);
  auto est = await_estimate();
  ASSERT_TRUE(est) << "no target estimate for the frame";
  EXPECT_TRUE(est->visible());
  EXPECT_NEAR(est->bearing_az_deg(), 0.0, 1.0);
  auto b = call("image_bright");
  ASSERT_EQ(b["isError"], false);
  EXPECT_EQ(b["structuredContent"]["assessment"], "OK for analysis");
  auto z = call("image_zoom", {{"scale", 0.5}});
  ASSERT_EQ(z["isError"], false) << z.dump().substr(0, 300);
  ASSERT_EQ(z["content"].size(), 2u);
  EXPECT_EQ(z["content"][1]["type"], "image");
  EXPECT_EQ(z["content"][1]["mimeType"], "image/png");
  std::string err;
  auto png = sm::codec::base64_decode(z["content"][1]["data"].get<std::string>(), &err);
  ASSERT_TRUE(png) << err;
  auto img = sm::codec::decode_png(png->data(), png->size(), &err);
  ASSERT_TRUE(img) << err;
  EXPECT_EQ(img->width, 1024);
  auto seg = call("part_segmentation");
  EXPECT_EQ(seg["content"][1]["mimeType"], "image/png");
  auto crop = call("image_crop", {{"x1", 0}, {"y1", 0}, {"x2", 5}, {"y2", 0}});
  EXPECT_EQ(crop["isError"], true) << "zero-area crop";
  auto lidar = call("lidar_info");
  ASSERT_EQ(lidar["isError"], false);
  EXPECT_NEAR(lidar["structuredContent"]["nearest_m"].get<double>(), truth_surface_, 0.05);
  auto zoom_bad = call("image_zoom", {{"scale", 0}});
  EXPECT_EQ(zoom_bad["isError"], true);
  EXPECT_NE(zoom_bad["content"][0]["text"].get<std::string>().find("argument 'scale' must be >= 0.1"), std::string::npos);
}

// Protocol row "knowledge" (README): under `spacemind` part_segmentation also counts the visible
// regions of each class; under `paper` it is the image alone, as the reference's tool returned it
// (exact counts would hand the inspection's component score to the model).
TEST_F(PerceptionComponentTest, UnderThePaperProtocolPartSegmentationIsTheImageWithoutCounts) {
  publish_frame(-6);
  ASSERT_TRUE(await_estimate());
  const auto ours = call("part_segmentation");
  EXPECT_NE(ours["content"][0]["text"].get<std::string>().find("visible part regions: "), std::string::npos) << ours.dump().substr(0, 300);
  EXPECT_TRUE(ours["structuredContent"].contains("parts"));
  client_.reset();
  comp_->stop();
  comp_ = sm::test::start_component(*host_, "perception.Perception", "perception", {{"protocol", "paper"}});
  ASSERT_TRUE(comp_);
  client_ = std::make_unique<sm::bus::Client<sm::ToolRequest, sm::ToolReply>>(*world_, sm::topics::tool_backend_service("perception"));
  ASSERT_TRUE(client_->wait_for_service(10s));
  ASSERT_TRUE(seg_w_->wait_for_match(1, 10s));
  publish_frame(-6);
  ASSERT_TRUE(await_estimate());
  const auto paper = call("part_segmentation");
  ASSERT_EQ(paper["isError"], false) << paper.dump().substr(0, 300);
  EXPECT_EQ(paper["content"][0]["text"], "segmentation 1024x1024");
  EXPECT_EQ(paper["content"][1]["mimeType"], "image/png") << "the image is still there";
  EXPECT_FALSE(paper["structuredContent"].contains("parts"));
}

TEST_F(PerceptionComponentTest, UnknownToolIsAProtocolError) {
  sm::ToolRequest r;
  r.mcp_json(R"({"method":"tools/call","params":{"name":"fly_to_mars"}})");
  auto rep = client_->call(r, 5s);
  ASSERT_TRUE(rep);
  EXPECT_TRUE(rep->is_error());
  EXPECT_EQ(json::parse(rep->mcp_json())["error"]["code"], -32602);
}

}  // namespace
