// Real meshes against the procedural models (prints figures; not a test): for each NASA FBX model,
// simulator frames/s (RGB + segmentation + LiDAR, as Simulator::capture renders them; no PNG
// encoding, which does not depend on the geometry) for the mesh and for the procedural model of
// the same satellite, side by side, from 11 m (the C1 start) and 4 m (the target filling the view),
// with the share of the image the target covers ("view": the frame time follows it, and a mesh in
// its file's axes shows the camera another side than the procedural model does).
//   mesh_bench [--frames N] [--threads N] [--camera airsim|vga] [--mesh-dir DIR]
//   --mesh-dir: where <satellite>.fbx are (default: the reference's, ../shared/reference/data/models)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "bench_util.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"
#include "spacemind/sim/mesh_loader.hpp"
#include "spacemind/sim/simulator.hpp"

using namespace sm::sim;

namespace {

struct Figure {
  double fps = 0, median_ms = 0, p99_ms = 0;
  double cover = 0;  // share of the image the target covers (frame time follows it)
};

Figure frame_rate(const SatelliteModel& m, const CameraModel& cam, double distance_m, int frames, int threads) {
  SimConfig cfg;
  cfg.render_threads = threads;
  cfg.camera = cam;
  cfg.initial.position = Vec3(-distance_m, 0, 0);
  cfg.lidar.noise_sigma_m = 0.01;
  Simulator s(m, cfg);
  std::vector<double> ms;
  Capture last;
  for (int i = 0; i < frames + 3; ++i) {
    s.pose_change(Vec3::Zero(), Euler{0, 0, i % 2 ? 0.01 : -0.01});
    auto t0 = std::chrono::steady_clock::now();
    last = s.capture(static_cast<std::uint64_t>(i + 1));
    auto t1 = std::chrono::steady_clock::now();
    if (i >= 3) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::size_t on_target = 0;
  for (std::size_t k = 0; k < last.segmentation.pixels.size(); k += 3)
    on_target += (last.segmentation.pixels[k] | last.segmentation.pixels[k + 1] | last.segmentation.pixels[k + 2]) != 0;
  auto st = sm::bench::summarize(ms);  // in ms here
  return {1000.0 / st.median_us, st.median_us, st.p99_us, 100.0 * on_target / (static_cast<double>(cam.width) * cam.height)};
}

std::size_t triangles(const SatelliteModel& m) {
  std::size_t n = 0;
  for (const auto& p : m.parts) n += p.mesh.triangles.size();
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  sm::codec::keep_large_buffers_in_heap();  // as sm-sim does
  const auto a = sm::cli::parse_or_exit(argc, argv, "mesh_bench",
                                        {sm::cli::Option::Int("frames", "N", "frames per figure", 1, 100000, 60),
                                         sm::cli::Option::Int("threads", "N", "render threads, as sm-sim --render-threads", 1, 64, 1),
                                         {"camera", "airsim|vga", "camera [airsim: 1024x1024]"},
                                         {"mesh-dir", "DIR", "folder of <satellite>.fbx [" SM_DEFAULT_MESH_DIR "]"}});
  const int frames = static_cast<int>(a.integer("frames", 60));
  const int threads = static_cast<int>(a.integer("threads", 1));
  const CameraModel cam = a.get("camera", "airsim") == "vga" ? CameraModel::vga() : CameraModel::airsim();
  const std::string dir = std::filesystem::path(a.get("mesh-dir", SM_DEFAULT_MESH_DIR)).lexically_normal().string();
  try {
    auto models = load_satellites(default_satellites_file());
    std::printf("mesh_bench: %dx%d, RGB + segmentation + LiDAR per frame, %d render thread(s), %d frames per figure, meshes from %s\n",
                cam.width, cam.height, threads, frames, dir.c_str());
    std::printf("%-13s %-5s | %-37s | %-37s | %s\n", "satellite", "range", "procedural: frames/s  median  p99  view",
                "FBX mesh:   frames/s  median  p99  view", "parts / triangles (procedural, mesh)");
    int meshes = 0;
    for (const auto& proc : models) {
      const std::string file = dir + "/" + proc.name + ".fbx";
      if (!std::filesystem::exists(file)) {
        std::printf("%-13s no %s: procedural only\n", proc.name.c_str(), file.c_str());
        continue;
      }
      ++meshes;
      auto t0 = std::chrono::steady_clock::now();
      const SatelliteModel mesh = load_mesh_model(file, proc);
      const double load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      for (double range : {11.0, 4.0}) {
        const Figure p = frame_rate(proc, cam, range, frames, threads), m = frame_rate(mesh, cam, range, frames, threads);
        std::printf(
            "%-13s %3.0f m | %9.1f %6.2f ms %6.2f ms %4.1f%% | %9.1f %6.2f ms %6.2f ms %4.1f%% | %zu / %zu, %zu / %zu (FBX load %.0f ms)\n",
            proc.name.c_str(), range, p.fps, p.median_ms, p.p99_ms, p.cover, m.fps, m.median_ms, m.p99_ms, m.cover, proc.parts.size(),
            triangles(proc), mesh.parts.size(), triangles(mesh), load_ms);
      }
    }
    if (meshes == 0) {
      std::fprintf(stderr, "mesh_bench: no <satellite>.fbx in %s (--mesh-dir DIR)\n", dir.c_str());
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mesh_bench: %s\n", e.what());
    return 2;
  }
  return 0;
}
