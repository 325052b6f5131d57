// The embedded simulator's world and sensors, without Redis: projection, exposure, segmentation,
// LiDAR, determinism, motion semantics, collisions, codecs. Writes PNG snapshots of every satellite
// under C1-C3 to build/test-output/snapshots for a reviewer to look at.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "referee.hpp"
#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/sim/simulator.hpp"
#include "support/test_support.hpp"

using namespace sm::sim;

namespace {

const std::vector<SatelliteModel>& models() {
  static const auto m = load_satellites(default_satellites_file());
  return m;
}
const SatelliteModel& model(const std::string& name) {
  const auto* m = find_model(models(), name);
  if (!m) throw std::runtime_error("no model " + name);
  return *m;
}
Pose pose_at(Vec3 p, double yaw = 0, double pitch = 0) { return Pose{p, quat_from_euler(Euler{pitch, 0, yaw})}; }
Pose looking_at_origin(const Vec3& camera) {
  // Body origin 1 m behind the camera on the line of sight.
  Vec3 fwd = (-camera).normalized();
  double yaw = std::atan2(fwd.y(), fwd.x()), pitch = std::asin(-fwd.z());
  Pose p{camera - fwd * kCameraOffsetM, quat_from_euler(Euler{pitch, 0, yaw})};
  return p;
}

TEST(SimFrames, PoseChangeTranslatesInTheBodyFrameBeforeRotating) {
  Pose p = pose_at(Vec3(-10, 0, 0), M_PI / 2);  // facing +y
  Pose q = apply_pose_change(p, Vec3(1, 0, 0), Euler{0, 0, 0});
  EXPECT_NEAR(q.position.y(), 1.0, 1e-12) << "forward is along the body x axis";
  Pose r = apply_pose_change(p, Vec3(0, 0, 0), Euler{0, 0, 0.1});
  EXPECT_NEAR(euler_from_quat(r.orientation).yaw, M_PI / 2 + 0.1, 1e-9) << "dyaw > 0 turns right";
  Pose up = apply_pose_change(pose_at(Vec3::Zero()), Vec3::Zero(), Euler{0.2, 0, 0});
  EXPECT_LT((up.orientation * Vec3::UnitX()).z(), 0) << "dpitch > 0 noses up (towards -z)";
  Euler e{0.3, -0.2, 2.0};
  Euler back = euler_from_quat(quat_from_euler(e));
  EXPECT_NEAR(back.pitch, e.pitch, 1e-9);
  EXPECT_NEAR(back.roll, e.roll, 1e-9);
  EXPECT_NEAR(back.yaw, e.yaw, 1e-9);
}

TEST(SimModels, EveryModelHasTheReferenceDiameterAndPartList) {
  const std::map<std::string, double> diameters = {{"CAPSTONE", 1.425685763},     {"IBEX", 1.545680344},    {"BioSentinel", 0.867181927},
                                                   {"New_Horizons", 2.975899696}, {"Huygens", 2.615347147}, {"Artemis", 1.0}};
  ASSERT_EQ(models().size(), 6u) << "the reference's five and the Artemis lab mock-up";
  for (const auto& [name, d] : diameters) {
    const auto& m = model(name);
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9), hi = -lo;
    for (const auto& p : m.parts)
      for (const auto& v : p.mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    EXPECT_NEAR((hi - lo).maxCoeff(), d, 1e-4) << name;
    EXPECT_LT(((hi + lo) * 0.5f).norm(), 1e-4) << name << " is centred on its bounding box";
    EXPECT_GE(m.part_counts().size(), 4u) << name;
  }
  EXPECT_EQ(model("New_Horizons").part_counts().at("dish_antenna"), 1);
  EXPECT_EQ(model("CAPSTONE").part_counts().at("solar_panel"), 2);
  EXPECT_EQ(model("Huygens").part_counts().at("heat_shield"), 1);
}

TEST(SimRender, TargetCentroidLandsWhereTheCameraProjectionSays) {
  for (const std::string name : {"Huygens"}) {  // axisymmetric: its silhouette centroid is its centre
    Renderer r(model(name), CameraModel::airsim(), LidarModel{});
    for (Vec3 pos : {Vec3(-9, 0, 0), Vec3(-9, 1.2, 0), Vec3(-8, -1.0, 0.8)}) {
      Pose p = pose_at(pos);
      Image8 seg;
      r.render(p, 0, nullptr, &seg);
      double su = 0, sv = 0, n = 0;
      for (int v = 0; v < seg.height; ++v)
        for (int u = 0; u < seg.width; ++u) {
          const auto* px = &seg.pixels[(static_cast<std::size_t>(v) * seg.width + u) * 3];
          if (px[0] | px[1] | px[2]) su += u + 0.5, sv += v + 0.5, ++n;
        }
      ASSERT_GT(n, 100) << name << " not visible from " << pos.transpose();
      double pu, pv;
      ASSERT_TRUE(r.project(p, Vec3::Zero(), &pu, &pv));
      EXPECT_NEAR(su / n, pu, 0.01 * seg.width) << name << " from " << pos.transpose();
      EXPECT_NEAR(sv / n, pv, 0.01 * seg.height) << name << " from " << pos.transpose();
    }
  }
}

TEST(SimRender, TargetRightOfCentreWhenItIsToTheRightInTheBodyFrame) {
  Renderer r(model("CAPSTONE"), CameraModel::vga(), LidarModel{});
  Image8 seg;
  r.render(pose_at(Vec3(-6, -1.5, 0)), 0, nullptr, &seg);  // target at body y > 0
  double su = 0, n = 0;
  for (int v = 0; v < seg.height; ++v)
    for (int u = 0; u < seg.width; ++u)
      if (seg.pixels[(static_cast<std::size_t>(v) * seg.width + u) * 3 + 0] |
          seg.pixels[(static_cast<std::size_t>(v) * seg.width + u) * 3 + 2])
        su += u, ++n;
  ASSERT_GT(n, 0);
  EXPECT_GT(su / n, seg.width / 2.0);
}

double mean_target_brightness(const Image8& rgb, const Image8& seg) {
  double s = 0, n = 0;
  for (std::size_t i = 0; i < rgb.pixels.size(); i += 3)
    if (seg.pixels[i] | seg.pixels[i + 1] | seg.pixels[i + 2]) s += (rgb.pixels[i] + rgb.pixels[i + 1] + rgb.pixels[i + 2]) / 3.0, ++n;
  return n ? s / n : 0;
}

TEST(SimRender, BrightnessRisesMonotonicallyWithExposureAndSaturates) {
  Renderer r(model("CAPSTONE"), CameraModel::vga(), LidarModel{});
  Pose p = pose_at(Vec3(-4, 0, 0));
  std::vector<double> means;
  Image8 rgb, seg;
  for (double ev = -3; ev <= 8; ev += 1) {
    r.render(p, ev, &rgb, &seg);
    means.push_back(mean_target_brightness(rgb, seg));
  }
  for (std::size_t i = 1; i < means.size(); ++i) EXPECT_GE(means[i], means[i - 1]) << "EV step " << i;
  EXPECT_GT(means[3], means[0] + 20) << "0 EV is clearly brighter than -3 EV";
  EXPECT_LT(means.back() - means[means.size() - 2], 3.0) << "saturated: +7 -> +8 EV changes little";
  std::size_t white = 0, lit = 0;
  for (std::size_t i = 0; i < rgb.pixels.size(); i += 3)
    if (seg.pixels[i] | seg.pixels[i + 1] | seg.pixels[i + 2]) ++lit, white += rgb.pixels[i] == 255;
  EXPECT_GT(white, lit / 3) << "at +8 EV a third of the target clips";
  // The background stays black at any exposure.
  EXPECT_EQ(rgb.pixels[0], 0);
}

TEST(SimRender, EachModelShowsItsDeclaredPartClassesInSegmentation) {
  for (const auto& m : models()) {
    Renderer r(m, CameraModel::airsim(), LidarModel{});
    std::set<std::array<std::uint8_t, 3>> seen;
    const double d = 2.5 * m.max_diameter_m + 1.0;
    const std::vector<Vec3> views = {Vec3(-d, 0, 0),
                                     Vec3(d, 0, 0),
                                     Vec3(0, -d, 0.01),
                                     Vec3(0, d, 0.01),
                                     Vec3(0.01, 0, -d),
                                     Vec3(0.01, 0, d),
                                     Vec3(-0.6 * d, -0.6 * d, -0.6 * d),
                                     Vec3(0.6 * d, 0.6 * d, 0.6 * d)};
    for (const Vec3& cam : views) {
      Image8 seg;
      r.render(looking_at_origin(cam), 0, nullptr, &seg);
      for (std::size_t i = 0; i < seg.pixels.size(); i += 3) seen.insert({seg.pixels[i], seg.pixels[i + 1], seg.pixels[i + 2]});
    }
    for (const auto& [cls, count] : m.part_counts()) {
      std::array<std::uint8_t, 3> colour{};
      for (const auto& c : m.classes)
        if (c.name == cls) colour = c.seg;
      EXPECT_TRUE(seen.count(colour)) << m.name << ": part class " << cls << " never visible";
    }
    std::size_t expected = m.part_counts().size() + 1;  // + black background
    EXPECT_EQ(seen.size(), expected) << m.name << ": only declared class colours appear";
  }
}

TEST(SimLidar, NearestPointMatchesTheGeometricSurfaceDistanceWithinNoise) {
  for (double sigma : {0.0, 0.02}) {
    LidarModel lm;
    lm.noise_sigma_m = sigma;
    Renderer r(model("CAPSTONE"), CameraModel::airsim(), lm);
    Pose p = pose_at(Vec3(-4, 0, 0));
    std::mt19937_64 noise(7);
    LidarScan s = r.lidar(p, noise, 42);
    ASSERT_GT(s.total_points, 300u);
    ASSERT_EQ(s.xyz.size(), 300u * 3) << "down-sampled to 300 points";
    double nearest = 1e9;
    for (std::size_t i = 0; i < s.xyz.size(); i += 3)
      nearest = std::min(
          nearest, std::sqrt(double(s.xyz[i]) * s.xyz[i] + double(s.xyz[i + 1]) * s.xyz[i + 1] + double(s.xyz[i + 2]) * s.xyz[i + 2]));
    const double truth = r.surface_distance(camera_position(p));
    EXPECT_NEAR(nearest, truth, 0.03 + 4 * sigma) << "sigma " << sigma;
    for (std::size_t i = 0; i < s.xyz.size(); i += 3) EXPECT_GT(s.xyz[i], 0) << "points are ahead (x forward)";
  }
}

TEST(SimLidar, RangeLimitAndOcclusionHold) {
  LidarModel lm;
  lm.range_max_m = 3.0;
  Renderer r(model("New_Horizons"), CameraModel::airsim(), lm);
  std::mt19937_64 noise(1);
  EXPECT_EQ(r.lidar(pose_at(Vec3(-8, 0, 0)), noise, 42).total_points, 0u) << "beyond range";
  LidarModel wide;
  wide.max_points = 100000;
  Renderer r2(model("IBEX"), CameraModel::airsim(), wide);
  Pose p = pose_at(Vec3(-5, 0, 0));
  LidarScan s = r2.lidar(p, noise, 42);
  ASSERT_GT(s.xyz.size(), 0u);
  // Rays near the boresight hit the bus's flat front face; its back face, ~1.1 m (scaled) behind,
  // must never show up: LiDAR returns are first hits only.
  std::vector<double> ranges;
  for (std::size_t i = 0; i < s.xyz.size(); i += 3)
    if (std::abs(s.xyz[i + 1]) < 0.1 && std::abs(s.xyz[i + 2]) < 0.1) ranges.push_back(s.xyz[i]);
  const int near_axis = static_cast<int>(ranges.size());
  ASSERT_GT(near_axis, 0);
  const double front = *std::min_element(ranges.begin(), ranges.end());
  for (double x : ranges) EXPECT_LT(x, front + 0.2) << "a return from behind the front face";
  EXPECT_GT(front, r2.surface_distance(camera_position(p)) - 1e-3);
  EXPECT_GT(near_axis, 0);
}

TEST(SimWorld, SameSeedGivesIdenticalFramesAndNoisyMotion) {
  SimConfig cfg;
  cfg.camera = CameraModel::vga();
  apply_preset(cfg, "rendezvous-hold-front", "C2", {"E3N", "E1"});
  cfg.lidar.noise_sigma_m = 0.01;
  Simulator a(model("IBEX"), cfg), b(model("IBEX"), cfg);
  for (auto* s : {&a, &b}) {
    s->pose_change(Vec3(2, 0, 0), Euler{0, 0, 0.1});
    s->pose_change(Vec3(1, 0.5, 0), Euler{0, 0, -0.05});
  }
  Capture ca = a.capture(1), cb = b.capture(1);
  EXPECT_EQ(ca.rgb.pixels, cb.rgb.pixels);
  EXPECT_EQ(ca.lidar.xyz, cb.lidar.xyz);
  EXPECT_EQ(sm::contract::pose_truth_message(ca.pose_truth), sm::contract::pose_truth_message(cb.pose_truth));
  cfg.seed = 43;
  Simulator c(model("IBEX"), cfg);
  c.pose_change(Vec3(2, 0, 0), Euler{0, 0, 0.1});
  c.pose_change(Vec3(1, 0.5, 0), Euler{0, 0, -0.05});
  EXPECT_NE(c.pose().position, a.pose().position) << "another seed, other noise";
}

TEST(SimWorld, PresetsSetInitialConditionsAndInjections) {
  SimConfig cfg;
  apply_preset(cfg, "inspection-diagnosis", "C2", {"E3F", "E4E"});
  EXPECT_EQ(cfg.initial.position, Vec3(-7, 2, -1));
  EXPECT_DOUBLE_EQ(cfg.initial_exposure, -2);
  EXPECT_EQ(cfg.fault_axis, "dx");
  EXPECT_DOUBLE_EQ(cfg.fault_scale, 0.5);
  EXPECT_EQ(cfg.exposure_disturb_step, 3);
  SimConfig s2;
  apply_preset(s2, "search-then-approach", "C3", {});
  EXPECT_NEAR(euler_from_quat(s2.initial.orientation).yaw, -0.5, 1e-12);
  EXPECT_THROW(apply_preset(s2, "rendezvous-hold-front", "C9", {}), std::runtime_error);
  EXPECT_THROW(apply_preset(s2, "rendezvous-hold-front", "C1", {"E7"}), std::runtime_error);
}

// Protocol row "initial conditions" (README): the paper's C2 is underexposed and C3 overexposed for
// every simulated task; the reference code's runner exposes only the inspection. Both by name.
TEST(SimWorld, ThePapersConditionsExposeEveryTaskAndTheReferenceCodesOnlyTheInspection) {
  for (const char* task : {"rendezvous-hold-front", "search-then-approach", "inspection-diagnosis", "fly-around-above"}) {
    SCOPED_TRACE(task);
    const bool inspection = std::string(task) == "inspection-diagnosis";
    for (const auto& [cond, ev] : std::vector<std::pair<const char*, double>>{{"C1", 0.0}, {"C2", -2.0}, {"C3", 2.0}}) {
      SimConfig paper, code;
      apply_preset(paper, task, cond, {}, "", "paper");
      apply_preset(code, task, cond, {}, "", "reference-code");
      EXPECT_DOUBLE_EQ(paper.initial_exposure, ev) << cond;
      EXPECT_DOUBLE_EQ(code.initial_exposure, inspection ? ev : 0.0) << cond;
      EXPECT_EQ(paper.initial.position, code.initial.position) << "the same poses: only the exposure differs";
    }
  }
  SimConfig lab;  // the lab's conditions are offsets in a room: no exposure in either
  apply_preset(lab, "lab-rendezvous", "C2", {}, "", "paper");
  EXPECT_DOUBLE_EQ(lab.initial_exposure, 0.0);
  try {
    apply_preset(lab, "rendezvous-hold-front", "C2", {}, "", "papers");
    ADD_FAILURE() << "an unknown condition set was taken";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown condition set 'papers' (known: paper, reference-code)"), std::string::npos) << e.what();
  }
}

TEST(SimWorld, ThrusterFaultScalesTheCommandedAxisAndExposureJumpsAtTheNthCommand) {
  SimConfig cfg;
  apply_preset(cfg, "rendezvous-hold-front", "C1", {"E3F", "E4E"});
  Simulator s(model("CAPSTONE"), cfg);
  s.pose_change(Vec3(2, 0, 0), Euler{});
  EXPECT_NEAR(s.pose().position.x(), -10.0, 1e-9) << "dx x 0.5";
  s.pose_change(Vec3::Zero(), Euler{});
  EXPECT_DOUBLE_EQ(s.exposure(), 0);
  s.pose_change(Vec3::Zero(), Euler{});
  EXPECT_DOUBLE_EQ(s.exposure(), -3) << "E4E at the 3rd pose change, zero commands included";
}

TEST(SimWorld, CollisionIsDetectedGeometricallyAndOnlyOnContact) {
  SimConfig cfg;
  Simulator s(model("New_Horizons"), cfg);  // starts at (-11, 0, 0)
  s.pose_change(Vec3(5, 0, 0), Euler{});
  EXPECT_EQ(s.collisions(), 0);
  s.pose_change(Vec3(0, 6, 0), Euler{});  // sideways, well clear
  s.pose_change(Vec3(0, -6, 0), Euler{});
  EXPECT_EQ(s.collisions(), 0);
  s.pose_change(Vec3(6, 0, 0), Euler{});  // through the dish
  EXPECT_EQ(s.collisions(), 1);
  EXPECT_TRUE(s.capture(1).pose_truth.collision.value_or(false));
}

TEST(SimWorld, OpenSurfacesAheadAreNotMistakenForContact) {
  // Huygens' heat shield is an open cone facing the servicer: a one-ray parity test called every
  // point in front of it "inside" (false collisions on every approach step).
  SimConfig cfg;
  Simulator s(model("Huygens"), cfg);  // starts at (-11, 0, 0)
  s.pose_change(Vec3(3, 0, 0), Euler{});
  s.pose_change(Vec3(3, 0, 0), Euler{});
  s.pose_change(Vec3(1, 0, 0), Euler{});
  EXPECT_EQ(s.collisions(), 0);
  EXPECT_GT(s.capture(1).pose_truth.surface_distance_m.value_or(0), 1.0);
  s.pose_change(Vec3(6, 0, 0), Euler{});  // into the probe
  EXPECT_EQ(s.collisions(), 1);
}

TEST(SimWorld, OrbitalModeDriftsBetweenCommandsAndCountsDeltaV) {
  SimConfig cfg;
  cfg.dynamics = "cw";
  cfg.initial.position = Vec3(-11, 0, -2);  // 2 m above the V-bar: not an equilibrium
  Simulator s(model("CAPSTONE"), cfg);
  s.advance(60);
  EXPECT_GT((s.pose().position - Vec3(-11, 0, -2)).norm(), 1e-3) << "CW drift";
  Vec3 before = s.pose().position;
  s.pose_change(Vec3(3, 0, 0), Euler{});
  EXPECT_GT(s.delta_v_used(), 0.0);
  EXPECT_NEAR((s.pose().position - before).x(), 3.0, 0.05) << "commanded displacement is reached";
  EXPECT_TRUE(s.capture(1).pose_truth.delta_v_used_mps.value_or(0) > 0);
  SimConfig vbar;
  vbar.dynamics = "cw";
  Simulator rest(model("CAPSTONE"), vbar);  // (-11, 0, 0): on the V-bar, at rest
  rest.advance(600);
  EXPECT_LT((rest.pose().position - Vec3(-11, 0, 0)).norm(), 1e-9);
}

TEST(SimCodec, PngRoundTripsThroughLibpngAndBase64IsStrict) {
  std::vector<std::uint8_t> px(64 * 48 * 3);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>(i * 7);
  auto png = sm::codec::encode_png(px.data(), 64, 48, 3);
  std::string b64 = sm::codec::base64_encode(png.data(), png.size());
  std::string err;
  auto raw = sm::codec::base64_decode(b64, &err);
  ASSERT_TRUE(raw) << err;
  auto img = sm::codec::decode_png(raw->data(), raw->size(), &err);
  ASSERT_TRUE(img) << err;
  EXPECT_EQ(img->width, 64);
  EXPECT_EQ(img->height, 48);
  EXPECT_EQ(img->pixels, px);
  EXPECT_FALSE(sm::codec::base64_decode(b64.substr(0, b64.size() - 3), &err)) << "truncated";
  EXPECT_FALSE(sm::codec::base64_decode("ab$d", &err)) << "bad character";
  EXPECT_FALSE(sm::codec::decode_png(png.data(), png.size() / 2, &err)) << "truncated PNG";
}

TEST(SimSnapshots, EverySatelliteUnderC1C2C3) {
  const std::string dir = std::string(SM_TEST_OUTPUT_DIR) + "/snapshots";
  std::filesystem::create_directories(dir);
  for (const auto& m : models())
    for (const std::string cond : {"C1", "C2", "C3"}) {
      SimConfig cfg;
      apply_preset(cfg, "rendezvous-hold-front", cond, {});
      cfg.initial.position.x() += 4.0;  // 4 m closer than the start, so the target fills more of the frame
      Simulator s(m, cfg);
      Capture c = s.capture(1);
      for (auto [img, kind] : {std::pair{&c.rgb, "rgb"}, std::pair{&c.segmentation, "seg"}}) {
        auto png = sm::codec::encode_png(img->pixels.data(), img->width, img->height, 3);
        std::ofstream(dir + "/" + m.name + "_" + cond + "_" + kind + ".png", std::ios::binary)
            .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
      }
      std::size_t lit = 0;
      for (auto p : c.segmentation.pixels) lit += p != 0;
      EXPECT_GT(lit, 0u) << m.name << " " << cond << " not in view";
    }
}

}  // namespace

TEST(SimRender, SharingARenderBetweenThreadsGivesTheSameFrames) {
  for (const char* name : {"CAPSTONE", "New_Horizons"}) {
    SimConfig one, three;
    one.initial.position = three.initial.position = Vec3(-4, 0.3, -0.2);  // close: the target fills many bands
    three.render_threads = 3;
    Simulator a(model(name), one), b(model(name), three);
    Capture ca = a.capture(1), cb = b.capture(1);
    EXPECT_GT(std::count_if(ca.rgb.pixels.begin(), ca.rgb.pixels.end(), [](std::uint8_t v) { return v > 0; }), 10000) << name;
    EXPECT_EQ(ca.rgb.pixels, cb.rgb.pixels) << name;
    EXPECT_EQ(ca.segmentation.pixels, cb.segmentation.pixels) << name;
  }
}

// The anomaly variants the simulator renders are the ones the annotations label: for every
// satellite, nominal and each variant, the rendered part classes and counts match the annotation
// the referee scores against.
TEST(SimAnomalies, RenderedPartsMatchTheAnnotationOfEveryVariant) {
  for (const auto& m : models()) {
    const auto annotations = sm::referee::load_annotations(sm::test::source_dir() + "/config/annotations/" + m.name + ".json");
    const auto& a = annotations.at(m.name);
    auto rendered = [](const SatelliteModel& s) {
      auto c = s.part_counts();
      c.erase("body");
      return c;
    };
    EXPECT_EQ(rendered(m), a.component_counts) << m.name << " nominal";
    for (const auto& [name, v] : a.variants) {
      ASSERT_TRUE(m.variants.count(name)) << m.name << " has no simulator variant " << name;
      std::map<std::string, int> expect = v.component_counts;
      EXPECT_EQ(rendered(m.with_variant(name)), expect) << m.name << " " << name;
    }
    for (const auto& [name, _] : m.variants) EXPECT_TRUE(a.variants.count(name)) << m.name << " " << name << " is not annotated";
  }
  EXPECT_THROW(models().front().with_variant("exploded"), std::runtime_error);
}

TEST(SimAnomalies, AMissingWingIsMissingFromTheSegmentation) {
  const auto& capstone = *find_model(models(), "CAPSTONE");
  SimConfig cfg;
  cfg.initial.position = Vec3(-4, 0, 0);
  Simulator nominal(capstone, cfg), damaged(capstone.with_variant("wing_missing"), cfg);
  auto panel_pixels = [](const Capture& c) {
    std::size_t n = 0;
    for (std::size_t i = 0; i + 2 < c.segmentation.pixels.size(); i += 3)
      n += c.segmentation.pixels[i] == 68 && c.segmentation.pixels[i + 1] == 136 && c.segmentation.pixels[i + 2] == 255;
    return n;
  };
  const auto a = panel_pixels(nominal.capture(1)), b = panel_pixels(damaged.capture(1));
  EXPECT_GT(a, 1000u);
  EXPECT_NEAR(static_cast<double>(b), a / 2.0, a * 0.1) << "one of the two wings is gone";
}
