// Simulator and gateway benchmark (prints figures; not a test).
//   1. simulator frames/s, one core: RGB + segmentation + LiDAR + 2 PNG encodes + base64 JSON, at
//      640x480 and 1024x1024, from the C1 start (11 m) and close in (3 m, target filling the view);
//   2. gateway latency: PUBLISH of a 1024x1024 frame on topic.img -> sm::Image sample on DDS
//      (real redis-server, gateway.Redis component, DDS reader in this process).
//   sim_bench [--frames N] [--threads N]   (--threads: as sm-sim --render-threads; default 1, one core)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <future>

#include "bench_util.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"
#include "spacemind/sim/simulator.hpp"
#include "support/test_support.hpp"

using namespace sm::sim;
using namespace std::chrono_literals;

namespace {

int g_threads = 1;

void sim_rate(const SatelliteModel& m, CameraModel cam, const char* label, double start_x, int frames) {
  SimConfig cfg;
  cfg.render_threads = g_threads;
  cfg.camera = cam;
  cfg.initial.position = Vec3(start_x, 0, 0);
  cfg.lidar.noise_sigma_m = 0.01;
  Simulator s(m, cfg);
  std::vector<double> ms;
  std::size_t bytes = 0;
  for (int i = 0; i < frames + 3; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    s.pose_change(Vec3(0, 0, 0), Euler{0, 0, i % 2 ? 0.01 : -0.01});
    Capture c = s.capture(static_cast<std::uint64_t>(i + 1));
    auto seg_job = std::async(g_threads > 1 ? std::launch::async : std::launch::deferred, [&c] {
      return sm::codec::encode_png(c.segmentation.pixels.data(), c.segmentation.width, c.segmentation.height, 3);
    });  // as sm-sim does
    auto rgb = sm::codec::encode_png(c.rgb.pixels.data(), c.rgb.width, c.rgb.height, 3);
    auto seg = seg_job.get();
    std::string a = sm::contract::image_message("x.png", c.stamp_ns, c.rgb.width, c.rgb.height, rgb);
    std::string b = sm::contract::image_message("x.png", c.stamp_ns, c.rgb.width, c.rgb.height, seg);
    std::string t = sm::contract::pose_truth_message(c.pose_truth);
    auto t1 = std::chrono::steady_clock::now();
    if (i >= 3) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count()), bytes += a.size();
  }
  auto st = sm::bench::summarize(ms);
  std::printf("sim %-9s %-24s %d thr %7.1f frames/s   median %6.2f ms  p99 %6.2f ms  (image message %zu KiB)\n", m.name.c_str(), label,
              g_threads, 1000.0 / st.median_us, st.median_us, st.p99_us, bytes / ms.size() / 1024);
}

void gateway_latency(int frames) {
  sm::test::use_loopback_transport();
  sm::test::RedisServer redis;
  const int domain = sm::test::unique_domain();
  sm::bus::Participant host({domain, "gw", ""}), obs({domain, "obs", ""});
  const auto* entry = sm::Registry::instance().find("gateway.Redis");
  sm::Params params(entry->info.params);
  params.load({{"redis_port", std::to_string(redis.port())}});
  auto gw = entry->factory(sm::Context{&host, "gateway_redis", "bench", std::move(params), {}});
  gw->start();
  gw->configure();
  gw->activate();
  sm::bus::Reader<sm::Image> images(obs, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  images.wait_for_match(1, 10s);
  sm::redis::Client cli;
  std::string err;
  cli.connect({"127.0.0.1", redis.port()}, &err);
  for (int i = 0; i < 100; ++i) {  // wait for the gateway's subscription
    auto r = cli.command({"PUBSUB", "NUMSUB", sm::contract::kImageChannel}, &err);
    if (r && r->elements.size() == 2 && r->elements[1].integer > 0) break;
    std::this_thread::sleep_for(50ms);
  }
  // A realistic frame: CAPSTONE from 5 m at 1024x1024.
  auto models = load_satellites(default_satellites_file());
  SimConfig cfg;
  cfg.initial.position = Vec3(-5, 0, 0);
  Simulator s(*find_model(models, "CAPSTONE"), cfg);
  Capture c = s.capture(1);
  auto png = sm::codec::encode_png(c.rgb.pixels.data(), c.rgb.width, c.rgb.height, 3);
  std::vector<double> us;
  for (int i = 0; i < frames + 5; ++i) {
    std::string msg = sm::contract::image_message("f.png", 1000 + i, 1024, 1024, png);
    auto t0 = std::chrono::steady_clock::now();
    cli.command({"PUBLISH", sm::contract::kImageChannel, msg}, &err);
    auto img = images.take_wait(5s);
    auto t1 = std::chrono::steady_clock::now();
    if (img && i >= 5) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  auto st = sm::bench::summarize(us);
  std::printf("gateway Redis PUBLISH -> DDS sm::Image, 1024x1024 PNG (%zu KiB): median %.2f ms  p99 %.2f ms  (n=%zu)\n", png.size() / 1024,
              st.median_us / 1000, st.p99_us / 1000, st.n);
  gw->stop();
}

}  // namespace

int main(int argc, char** argv) {
  sm::codec::keep_large_buffers_in_heap();  // as sm-sim does
  int frames = 60;
  const auto a = sm::cli::parse_or_exit(argc, argv, "sim_bench",
                                        {sm::cli::Option::Int("frames", "N", "frames per figure", 1, 100000, 60),
                                         sm::cli::Option::Int("threads", "N", "render threads", 1, 64)});
  frames = static_cast<int>(a.integer("frames", 60));
  if (a.has("threads")) g_threads = static_cast<int>(a.integer("threads"));
  auto models = load_satellites(default_satellites_file());
  for (const char* name : {"CAPSTONE", "New_Horizons"}) {
    const SatelliteModel& m = *find_model(models, name);
    sim_rate(m, CameraModel::vga(), "640x480 at 11 m", -11, frames);
    sim_rate(m, CameraModel::vga(), "640x480 at 3 m", -4, frames);
    sim_rate(m, CameraModel::airsim(), "1024x1024 at 11 m", -11, frames);
    sim_rate(m, CameraModel::airsim(), "1024x1024 at 3 m", -4, frames);
  }
  gateway_latency(frames);
  return 0;
}
