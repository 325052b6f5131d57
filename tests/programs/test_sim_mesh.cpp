// The embedded simulator on real meshes (mesh_loader.hpp): the NASA FBX models of ../shared (skipped
// when that folder is absent) rendered with segmentation from a standard viewpoint, their scale,
// part classes and variants; and, with no shared data, the mapping rules on a small OBJ written
// here, the fallback to the procedural model and clear errors for bad files. Snapshots go to the
// test's temp dir and build/test-output/mesh_snapshots for a reviewer to look at.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "spacemind/codec/png.hpp"
#include "spacemind/sim/mesh_loader.hpp"
#include "spacemind/sim/simulator.hpp"
#include "support/test_support.hpp"

using namespace sm::sim;
namespace fs = std::filesystem;

namespace {

using Rgb = std::array<std::uint8_t, 3>;

const std::vector<SatelliteModel>& procedural() {
  static const auto m = load_satellites(default_satellites_file());
  return m;
}
const SatelliteModel& procedural(const std::string& name) {
  const auto* m = find_model(procedural(), name);
  if (!m) throw std::runtime_error("no model " + name);
  return *m;
}

// The reference's meshes, found relative to the source tree as ../shared.
std::string models_dir() { return (fs::path(sm::test::source_dir()).parent_path() / "shared" / "reference" / "data" / "models").string(); }
#define SKIP_WITHOUT_SHARED_MODELS() \
  if (!fs::is_directory(models_dir())) GTEST_SKIP() << "../shared is absent: the NASA FBX models are expected in " << models_dir()

const SatelliteModel& mesh(const std::string& name) {
  static std::map<std::string, SatelliteModel> cache;
  auto it = cache.find(name);
  if (it == cache.end()) it = cache.emplace(name, load_mesh_model(models_dir() + "/" + name + ".fbx", procedural(name))).first;
  return it->second;
}

std::string temp_dir(const std::string& name) {
  fs::path d = fs::path(sm::test::write_temp_file(name + ".keep", "")).parent_path() / name;
  fs::create_directories(d);
  return d.string();
}

void write_png(const std::string& path, const Image8& img) {
  auto png = sm::codec::encode_png(img.pixels.data(), img.width, img.height, 3);
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
}

Pose looking_at_origin(const Vec3& camera) {
  const Vec3 fwd = (-camera).normalized();
  return Pose{camera - fwd * kCameraOffsetM, quat_from_euler(Euler{std::asin(-fwd.z()), 0, std::atan2(fwd.y(), fwd.x())})};
}

// The standard viewpoint of the mesh snapshots: from the file's +x/+y/+z octant, 2 diameters out (the
// whole model fits the 50 deg view), with the sun over the camera's shoulder.
Vec3 standard_view(const SatelliteModel& m) { return Vec3(0.6, 1.0, 0.45).normalized() * (2.0 * m.max_diameter_m); }
Lighting sun_behind(const Vec3& camera) {
  Lighting l;
  l.to_sun = (camera.normalized() + Vec3(0, 0, -0.4)).normalized();
  return l;
}

std::set<std::string> classes_seen(const SatelliteModel& m, const Image8& seg) {
  std::map<Rgb, std::string> by_colour;
  for (const auto& c : m.classes) by_colour[c.seg] = c.name;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < seg.pixels.size(); i += 3) {
    const Rgb px{seg.pixels[i], seg.pixels[i + 1], seg.pixels[i + 2]};
    if (px == Rgb{0, 0, 0}) continue;
    auto it = by_colour.find(px);
    seen.insert(it == by_colour.end() ? "?" : it->second);
  }
  return seen;
}

void expect_extent(const SatelliteModel& m) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9), hi = -lo;
  for (const auto& p : m.parts)
    for (const auto& v : p.mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  EXPECT_NEAR((hi - lo).maxCoeff(), m.max_diameter_m, 1e-5 * m.max_diameter_m) << m.name << ": largest bounding-box dimension";
  EXPECT_LT(((hi + lo) * 0.5f).norm(), 1e-5 * m.max_diameter_m) << m.name << " is centred on its bounding box";
}

// What config/sim/mesh_parts.json makes of each file's nodes.
const std::map<std::string, std::map<std::string, int>>& expected_parts() {
  static const std::map<std::string, std::map<std::string, int>> e = {
      {"CAPSTONE", {{"body", 1}, {"payload", 1}, {"solar_panel", 2}, {"thruster", 1}}},
      {"Huygens", {{"body", 1}, {"heat_shield", 1}}},
      {"IBEX", {{"body", 1}, {"omni_antenna", 1}, {"payload", 2}, {"solar_panel", 1}, {"thruster", 1}}},
      {"New_Horizons", {{"adapter_ring", 1}, {"body", 1}, {"dish_antenna", 1}, {"payload", 1}, {"rtg", 1}}},
  };
  return e;
}

TEST(SimMesh, EachFbxModelHasTheReferenceDiameterAndItsMappedParts) {
  SKIP_WITHOUT_SHARED_MODELS();
  for (const auto& [name, parts] : expected_parts()) {
    const SatelliteModel& m = mesh(name);
    EXPECT_EQ(m.source, models_dir() + "/" + name + ".fbx");
    EXPECT_DOUBLE_EQ(m.max_diameter_m, procedural(name).max_diameter_m);
    expect_extent(m);
    EXPECT_EQ(m.part_counts(), parts) << name;
    std::size_t triangles = 0;
    for (const auto& p : m.parts) triangles += p.mesh.triangles.size();
    EXPECT_GT(triangles, 500u) << name << ": the real mesh, not a handful of primitives";
  }
}

TEST(SimMesh, SnapshotOfEachFbxModelWithSegmentation) {
  SKIP_WITHOUT_SHARED_MODELS();
  const std::string tmp = temp_dir("mesh_snapshots"), keep = std::string(SM_TEST_OUTPUT_DIR) + "/mesh_snapshots";
  fs::create_directories(keep);
  // The classes the standard view shows (the rest are behind; the next test finds every class).
  const std::map<std::string, std::set<std::string>> shown = {
      {"CAPSTONE", {"body", "payload", "solar_panel"}},
      {"Huygens", {"heat_shield"}},  // the shield's side; the back platform is behind it
      {"IBEX", {"body", "omni_antenna", "payload", "solar_panel"}},
      {"New_Horizons", {"body", "dish_antenna", "payload", "rtg"}},
  };
  for (const auto& [name, want] : shown) {
    const SatelliteModel& m = mesh(name);
    Renderer r(m, CameraModel{512, 512, 50.0}, LidarModel{}, sun_behind(standard_view(m)));
    Image8 rgb, seg;
    r.render(looking_at_origin(standard_view(m)), 0, &rgb, &seg);
    for (const auto& dir : {tmp, keep}) {
      write_png(dir + "/" + name + "_rgb.png", rgb);
      write_png(dir + "/" + name + "_seg.png", seg);
    }
    EXPECT_TRUE(fs::file_size(tmp + "/" + name + "_seg.png") > 0);
    std::size_t target = 0, target_lit = 0, background_lit = 0;
    for (std::size_t i = 0; i < seg.pixels.size(); i += 3) {
      const bool on_target = seg.pixels[i] || seg.pixels[i + 1] || seg.pixels[i + 2];
      const bool lit = rgb.pixels[i] || rgb.pixels[i + 1] || rgb.pixels[i + 2];
      target += on_target;
      target_lit += on_target && lit;
      background_lit += !on_target && lit;
    }
    const double cover = static_cast<double>(target) / (512.0 * 512.0);
    EXPECT_GT(cover, 0.05) << name << " fills too little of the view";
    EXPECT_LT(cover, 0.9) << name << " should fit the view";
    EXPECT_GT(target_lit, target * 99 / 100) << name << ": the image is dark where the target is";
    EXPECT_EQ(background_lit, 0u) << name << ": the image shows something where the segmentation has no target";
    const auto seen = classes_seen(m, seg);
    EXPECT_EQ(seen.count("?"), 0u) << name << ": a segmentation colour that is no part class";
    for (const auto& c : want) EXPECT_TRUE(seen.count(c)) << name << ": no " << c << " in the segmentation";
    for (const auto& c : seen) EXPECT_TRUE(m.part_counts().count(c)) << name << ": " << c << " seen but not a part of the model";
  }
}

TEST(SimMesh, EveryMappedPartClassIsVisibleFromSomeSide) {
  SKIP_WITHOUT_SHARED_MODELS();
  for (const auto& [name, parts] : expected_parts()) {
    const SatelliteModel& m = mesh(name);
    Renderer r(m, CameraModel{256, 256, 50.0}, LidarModel{});
    std::set<std::string> seen;
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -1; k <= 1; ++k) {
          if (!i && !j && !k) continue;
          Image8 seg;
          r.render(looking_at_origin(Vec3(i, j, k + 0.01).normalized() * 2.5 * m.max_diameter_m), 0, nullptr, &seg);
          const auto s = classes_seen(m, seg);
          seen.insert(s.begin(), s.end());
        }
    std::set<std::string> want;
    for (const auto& [c, _] : parts) want.insert(c);
    EXPECT_EQ(seen, want) << name;
  }
}

TEST(SimMesh, TheSimulatorFliesAMeshWithLidarAndCollisions) {
  SKIP_WITHOUT_SHARED_MODELS();
  SimConfig cfg;
  cfg.camera = CameraModel::vga();
  apply_preset(cfg, "rendezvous-hold-front", "C1", {});
  Simulator s(mesh("New_Horizons"), cfg);
  Capture c = s.capture(1);
  EXPECT_FALSE(classes_seen(mesh("New_Horizons"), c.segmentation).empty()) << "the C1 start sees the target";
  ASSERT_GT(c.lidar.total_points, 0u);
  double nearest = 1e9;
  for (std::size_t i = 0; i + 2 < c.lidar.xyz.size(); i += 3)
    nearest = std::min(nearest, Vec3(c.lidar.xyz[i], c.lidar.xyz[i + 1], c.lidar.xyz[i + 2]).norm());
  // the whole target is inside the LiDAR's view: its nearest return is about the nearest surface point
  const double surface = s.renderer().surface_distance(camera_position(s.pose()));
  EXPECT_GT(nearest, surface - 0.05);
  EXPECT_LT(nearest, surface + 0.5);
  EXPECT_LT(surface, camera_position(s.pose()).norm() - 0.5) << "the mesh, not a point at its centre";
  s.set_pose(0.0, 0.0, 0.0, std::nullopt, std::nullopt, std::nullopt);  // straight into the bus
  EXPECT_GE(s.collisions(), 1) << "flying through the mesh is a collision";
}

TEST(SimMesh, VariantsRemoveMappedPartsAndRefuseWhatTheMeshLacks) {
  SKIP_WITHOUT_SHARED_MODELS();
  EXPECT_EQ(mesh("CAPSTONE").with_variant("wing_missing").part_counts().at("solar_panel"), 1);
  EXPECT_EQ(mesh("IBEX").with_variant("antenna_broken").part_counts().count("omni_antenna"), 0u);
  EXPECT_DOUBLE_EQ(mesh("Huygens").variants.at("tumbling").spin_deg_s, procedural("Huygens").variants.at("tumbling").spin_deg_s);
  for (const std::string name : {"CAPSTONE", "New_Horizons", "Huygens"}) {  // no separate antenna node in these files
    ASSERT_TRUE(mesh(name).unavailable_variants.count("antenna_broken")) << name;
    try {
      mesh(name).with_variant("antenna_broken");
      ADD_FAILURE() << name << ": antenna_broken cannot be shown on this mesh";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("cannot show anomaly 'antenna_broken'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(name + ".fbx"), std::string::npos) << e.what();
    }
  }
}

// A small OBJ (assimp reads it like the FBX files): three named boxes.
std::string write_obj(const std::string& dir, const std::string& file) {
  std::ostringstream o;
  int base = 1;
  auto box = [&](const char* name, float x0, float y0, float z0, float x1, float y1, float z1) {
    o << "o " << name << "\n";
    for (int i = 0; i < 8; ++i) o << "v " << ((i & 1) ? x1 : x0) << " " << ((i & 2) ? y1 : y0) << " " << ((i & 4) ? z1 : z0) << "\n";
    const int q[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    for (const auto& f : q) o << "f " << base + f[0] << " " << base + f[1] << " " << base + f[2] << " " << base + f[3] << "\n";
    base += 8;
  };
  box("main_body1", -10, -10, -10, 10, 10, 10);
  box("solar_panel1", -5, 10, -40, 5, 11, 40);  // the longest dimension: 80 units along z
  box("strut", 10, -1, -1, 14, 1, 1);
  const std::string path = dir + "/" + file;
  std::ofstream(path) << o.str();
  return path;
}

TEST(SimMeshLoader, NodesGetTheirClassFromTheRulesAndTheModelIsScaled) {
  const std::string dir = temp_dir("mesh_rules");
  const std::string obj = write_obj(dir, "three.obj");
  const SatelliteModel& like = procedural("CAPSTONE");
  SatelliteModel m = load_mesh_model(obj, like);  // the shipped mapping: common rules, default class body
  EXPECT_EQ(m.part_counts(), (std::map<std::string, int>{{"body", 2}, {"solar_panel", 1}}));
  expect_extent(m);
  EXPECT_EQ(m.name, "CAPSTONE");
  EXPECT_EQ(m.source, obj);
  // A model's own rules come first, may rename, recolour and pick another default class.
  const std::string rules = sm::test::write_temp_file("mesh_parts_test.json", R"({
    "default_class": "payload",
    "common": [{"node": "main_body*", "class": "body"}],
    "models": {"CAPSTONE": {"rules": [{"node": "solar_panel?", "class": "solar_panel", "label": "solar_array_right", "albedo": [0.1, 0.2, 0.3]}]}}})");
  m = load_mesh_model(obj, like, rules);
  EXPECT_EQ(m.part_counts(), (std::map<std::string, int>{{"body", 1}, {"payload", 1}, {"solar_panel", 1}}));
  auto panel = std::find_if(m.parts.begin(), m.parts.end(), [](const Part& p) { return p.label == "solar_array_right"; });
  ASSERT_NE(panel, m.parts.end());
  EXPECT_FLOAT_EQ(panel->albedo.z(), 0.3f);
  // wing_missing removes solar_array_right, which this mesh now has; antenna_broken's part it lacks
  EXPECT_EQ(m.with_variant("wing_missing").part_counts().count("solar_panel"), 0u);
  EXPECT_TRUE(m.variants.count("tumbling"));
  EXPECT_THROW(m.with_variant("antenna_broken"), std::runtime_error);
  // a class the palette does not have: the error names the mapping file and the class
  const std::string bad = sm::test::write_temp_file("mesh_parts_bad.json", R"({"common": [{"node": "*", "class": "warp_drive"}]})");
  try {
    load_mesh_model(obj, like, bad);
    ADD_FAILURE() << "an unknown class must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("warp_drive"), std::string::npos) << e.what();
  }
}

TEST(SimMeshLoader, AMissingFileFallsBackToTheProceduralModelWithAMessage) {
  const std::string dir = temp_dir("mesh_fallback");  // no BioSentinel.fbx here (nor in the reference)
  std::string note = "stale";
  SatelliteModel m = select_model(procedural("BioSentinel"), dir, &note);
  EXPECT_TRUE(m.source.empty()) << "the procedural model";
  EXPECT_EQ(m.part_counts(), procedural("BioSentinel").part_counts());
  EXPECT_NE(note.find(dir + "/BioSentinel.fbx"), std::string::npos) << note;
  EXPECT_NE(note.find("procedural"), std::string::npos) << note;
  m = select_model(procedural("CAPSTONE"), "", &note);
  EXPECT_TRUE(m.source.empty());
  EXPECT_TRUE(note.empty()) << "no --mesh-dir: the procedural model, nothing to say";
  EXPECT_THROW(select_model(procedural("CAPSTONE"), dir + "/no-such-dir", &note), std::runtime_error) << "a mistyped directory is an error";
  write_obj(dir, "CAPSTONE.obj");
  EXPECT_TRUE(select_model(procedural("CAPSTONE"), dir, &note).source.empty()) << "only <name>.fbx is looked for";
  EXPECT_NE(note.find("CAPSTONE.fbx"), std::string::npos) << note;
}

TEST(SimMeshLoader, BadFilesGiveAClearErrorNamingTheFile) {
  const std::string dir = temp_dir("mesh_bad");
  const SatelliteModel& like = procedural("CAPSTONE");
  auto expect_error = [&](const std::string& path, const std::string& what) {
    try {
      load_mesh_model(path, like);
      ADD_FAILURE() << what << ": no error";
    } catch (const std::runtime_error& e) { EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << what << ": " << e.what(); }
  };
  std::string garbage(4096, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>((i * 2654435761u) >> 13);
  std::ofstream(dir + "/CAPSTONE.fbx", std::ios::binary) << garbage;
  expect_error(dir + "/CAPSTONE.fbx", "garbage");
  std::ofstream(dir + "/text.fbx") << "; FBX 7.4.0 project file\nthis is not one\n";
  expect_error(dir + "/text.fbx", "text");
  std::ofstream(dir + "/empty.fbx").flush();
  expect_error(dir + "/empty.fbx", "empty");
  expect_error(dir + "/absent.fbx", "absent");
  expect_error(dir, "a directory");
  std::ofstream(dir + "/lines.obj") << "o wire\nv 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2 3\n";
  expect_error(dir + "/lines.obj", "lines only, no triangles");
  // through select_model, as sm-sim calls it: the garbage CAPSTONE.fbx is an error, not a fallback
  try {
    select_model(like, dir);
    ADD_FAILURE() << "a bad mesh must not silently fall back";
  } catch (const std::runtime_error& e) { EXPECT_NE(std::string(e.what()).find(dir + "/CAPSTONE.fbx"), std::string::npos) << e.what(); }
}

}  // namespace
