// Perception tools on real frames from the simulator: brightness under C1/C2/C3 exposure, crop,
// zoom in and out, LiDAR summary against known geometry, target estimate.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "perception_tools.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/sim/simulator.hpp"

using namespace sm::perception;
namespace sim = sm::sim;

namespace {

const sim::SatelliteModel& capstone() {
  static const auto models = sim::load_satellites(sim::default_satellites_file());
  return *sim::find_model(models, "CAPSTONE");
}

struct Frame {
  cv::Mat rgb, seg;
  sim::LidarScan lidar;
  double surface_m = 0;
};

Frame frame(const std::string& condition, double extra_ev = 0, sim::Vec3 offset = sim::Vec3::Zero()) {
  sim::SimConfig cfg;
  cfg.camera = sim::CameraModel::airsim();
  sim::apply_preset(cfg, "inspection-diagnosis", condition, {});
  cfg.initial.position += offset;
  cfg.initial_exposure += extra_ev;
  sim::Simulator s(capstone(), cfg);
  sim::Capture c = s.capture(1);
  Frame f;
  f.rgb = cv::Mat(c.rgb.height, c.rgb.width, CV_8UC3, c.rgb.pixels.data()).clone();
  f.seg = cv::Mat(c.segmentation.height, c.segmentation.width, CV_8UC3, c.segmentation.pixels.data()).clone();
  f.lidar = c.lidar;
  f.surface_m = c.pose_truth.surface_distance_m.value_or(0);
  return f;
}

// The reference's formula, written out plainly.
double reference_mean(const cv::Mat& rgb) {
  std::vector<double> g;
  double sum = 0;
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      auto p = rgb.at<cv::Vec3b>(y, x);
      double v = 0.2989 * p[0] + 0.5870 * p[1] + 0.1140 * p[2];
      g.push_back(v);
      sum += v;
    }
  const double thr = sum / g.size();
  double s = 0, n = 0;
  for (double v : g)
    if (v > thr) s += v, ++n;
  return n ? s / n : thr;
}

TEST(PerceptionBrightness, FollowsExposureAcrossC1C2C3AndMatchesTheReferenceFormula) {
  Frame c1 = frame("C1"), c2 = frame("C2"), c3 = frame("C3");
  Brightness b1 = brightness(c1.rgb), b2 = brightness(c2.rgb), b3 = brightness(c3.rgb);
  EXPECT_NEAR(b1.mean, reference_mean(c1.rgb), 0.05);
  EXPECT_NEAR(b2.mean, reference_mean(c2.rgb), 0.05);
  EXPECT_LT(b2.mean, b1.mean) << "C2 is under-exposed (-2 EV)";
  EXPECT_GT(b3.mean, b1.mean) << "C3 is over-exposed (+2 EV)";
  EXPECT_EQ(b1.assessment, "OK for analysis") << brightness_text(b1);
  EXPECT_EQ(brightness(frame("C2", -3).rgb).assessment, "Too dark, increase exposure");
  EXPECT_EQ(brightness(frame("C3", 3).rgb).assessment, "Too bright, reduce exposure");
  EXPECT_EQ(brightness_text(b1).rfind("Brightness: mean=", 0), 0u);
  EXPECT_DOUBLE_EQ(b1.min, 0.0) << "black sky";
}

TEST(PerceptionCrop, CopiesTheRegionInAnyCornerOrderAndClamps) {
  Frame f = frame("C1");
  std::string err;
  auto a = crop(f.rgb, 600, 400, 424, 624, &err);  // corners swapped
  ASSERT_TRUE(a) << err;
  EXPECT_EQ(a->cols, 176);
  EXPECT_EQ(a->rows, 224);
  EXPECT_EQ(cv::norm(*a, f.rgb(cv::Rect(424, 400, 176, 224)), cv::NORM_INF), 0.0);
  auto clamped = crop(f.rgb, -50, -50, 100, 100, &err);
  ASSERT_TRUE(clamped);
  EXPECT_EQ(clamped->cols, 100);
  EXPECT_FALSE(crop(f.rgb, 10, 10, 10, 50, &err)) << "zero width";
  EXPECT_NE(err.find("no area"), std::string::npos);
  EXPECT_FALSE(crop(f.rgb, 2000, 2000, 3000, 3000, &err)) << "outside";
}

double target_fraction(const cv::Mat& rgb) { return estimate_target(rgb, false, 50).apparent_size; }

TEST(PerceptionZoom, ZoomsInAndReallyZoomsOutKeepingTheImageSize) {
  Frame f = frame("C1");
  std::string err;
  const double base = target_fraction(f.rgb);
  ASSERT_GT(base, 0.001);
  auto in = zoom(f.rgb, 2.0, &err);
  ASSERT_TRUE(in) << err;
  EXPECT_EQ(in->size(), f.rgb.size());
  EXPECT_NEAR(target_fraction(*in) / base, 4.0, 0.6) << "x2 zoom in: 4x the area";
  auto out = zoom(f.rgb, 0.5, &err);
  ASSERT_TRUE(out) << err;
  EXPECT_EQ(out->size(), f.rgb.size());
  EXPECT_NEAR(target_fraction(*out) / base, 0.25, 0.06) << "x0.5 zooms out: a quarter of the area";
  EXPECT_EQ(out->at<cv::Vec3b>(2, 2), cv::Vec3b(0, 0, 0)) << "black border around the shrunk view";
  EXPECT_FALSE(zoom(f.rgb, 0.0, &err));
  EXPECT_NE(err.find("between 0.1"), std::string::npos);
  EXPECT_FALSE(zoom(f.rgb, 100, &err));
}

TEST(PerceptionLidar, SummaryMatchesTheKnownGeometry) {
  Frame f = frame("C1");
  auto s = sm::lidar::summarize(f.lidar.xyz);
  ASSERT_TRUE(s.nearest_m);
  EXPECT_EQ(s.points, f.lidar.xyz.size() / 3);
  EXPECT_NEAR(*s.nearest_m, f.surface_m, 0.05) << "nearest return = distance to the surface";
  EXPECT_NEAR(s.nearest.norm(), *s.nearest_m, 1e-9) << "the nearest point is the one at that range";
  EXPECT_NEAR(s.centre.y, 0.0, 0.1) << "target dead ahead";
  EXPECT_GT(s.min.x, 0);
  EXPECT_GE(s.max.x, s.min.x);
  const std::string text = lidar_text(s);
  EXPECT_EQ(text.rfind("LiDAR: ", 0), 0u);
  EXPECT_NE(text.find("nearest surface distance="), std::string::npos);
  EXPECT_EQ(lidar_text(sm::lidar::summarize(std::vector<float>{})), "LiDAR: No point cloud. Target may be out of FOV.");
  EXPECT_TRUE(sm::lidar::summarize(std::vector<float>{1.0f, 2.0f}).empty()) << "a partial point is no return";
  EXPECT_TRUE(sm::lidar::summarize(std::vector<float>{0, 0, 0, NAN, 1, 1}).empty()) << "zero and non-finite points are no returns";
}

TEST(PerceptionTarget, BearingSignsFollowTheBodyFrame) {
  Frame right = frame("C1", 0, sim::Vec3(0, -1.0, 0));  // servicer moved left: target to the right
  auto t = estimate_target(right.seg, true, 50);
  ASSERT_TRUE(t.visible);
  EXPECT_GT(t.bearing_az_deg, 5);
  Frame below = frame("C1", 0, sim::Vec3(0, 0, -1.0));  // servicer moved up: target below
  auto b = estimate_target(below.seg, true, 50);
  EXPECT_LT(b.bearing_el_deg, -5);
  EXPECT_FALSE(estimate_target(cv::Mat::zeros(100, 100, CV_8UC3), true, 50).visible);
}

TEST(PerceptionDecode, PngAndRawEncodingsDecodeToRgb) {
  Frame f = frame("C1");
  auto png = sm::codec::encode_png(f.rgb.data, f.rgb.cols, f.rgb.rows, 3);
  std::string err;
  auto a = decode_to_rgb("png", 0, 0, 0, png, &err);
  ASSERT_TRUE(a) << err;
  EXPECT_EQ(cv::norm(*a, f.rgb, cv::NORM_INF), 0.0);
  cv::Mat bgr;
  cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> raw(bgr.data, bgr.data + bgr.total() * 3);
  auto b = decode_to_rgb("bgr8", bgr.cols, bgr.rows, bgr.cols * 3, raw, &err);
  ASSERT_TRUE(b) << err;
  EXPECT_EQ(cv::norm(*b, f.rgb, cv::NORM_INF), 0.0);
  EXPECT_FALSE(decode_to_rgb("png", 0, 0, 0, {1, 2, 3}, &err));
  EXPECT_FALSE(decode_to_rgb("yuv422", 4, 4, 8, raw, &err));
  EXPECT_FALSE(decode_to_rgb("rgb8", 4000, 4000, 12000, raw, &err)) << "short buffer";
}

}  // namespace
