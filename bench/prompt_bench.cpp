// prompt_bench: the agent-side cost of one model request at 1024x1024, without the model: the
// image fitted to 640 px (decode, resize, PNG encode), the request body, and the trace line with
// its image file. Prints median and p99 over N repetitions.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/sim/model.hpp"
#include "spacemind/sim/simulator.hpp"
#include "spacemind/vlm/client.hpp"

using Clock = std::chrono::steady_clock;

static void report(const char* what, std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  std::printf("%-34s median %7.2f ms   p99 %7.2f ms   (n=%zu)\n", what, ms[ms.size() / 2],
              ms[std::min(ms.size() - 1, ms.size() * 99 / 100)], ms.size());
}

int main(int argc, char** argv) {
  sm::codec::keep_large_buffers_in_heap();  // as spacemind does
  const auto a = sm::cli::parse_or_exit(argc, argv, "prompt_bench", {sm::cli::Option::Int("rounds", "N", "prompts built", 1, 1000000, 50)});
  const int n = static_cast<int>(a.integer("rounds", 50));
  auto models = sm::sim::load_satellites(sm::sim::default_satellites_file());
  sm::sim::SimConfig cfg;
  cfg.initial.position = sm::sim::Vec3(-4, 0, 0);
  sm::sim::Simulator sim(*sm::sim::find_model(models, "CAPSTONE"), cfg);
  auto cap = sim.capture(1);
  auto png = sm::codec::encode_png(cap.rgb.pixels.data(), cap.rgb.width, cap.rgb.height, 3);
  sm::vlm::Image img{std::string(png.begin(), png.end()), "image/png"};
  std::printf("frame %dx%d, PNG %zu bytes\n", cap.rgb.width, cap.rgb.height, img.bytes.size());
  sm::vlm::ModelConfig c;
  c.base_url = "http://127.0.0.1:9/v1";
  c.model = "bench";
  c.max_image_side = 640;
  auto dir = std::filesystem::temp_directory_path() / ("prompt-bench-" + std::to_string(::getpid()));
  auto trace = std::make_shared<sm::vlm::TraceWriter>(dir.string());
  sm::vlm::Client client(c, trace);
  sm::vlm::ChatRequest r;
  r.system = std::string(2600, 's');
  r.text = {std::string(1200, 'm'), std::string(400, 't')};
  r.images = {img};
  std::vector<double> fit, body, line;
  for (int i = 0; i < n; ++i) {
    auto t0 = Clock::now();
    auto f = sm::vlm::fit_image(img, 640);
    auto t1 = Clock::now();
    auto b = client.request_body(r).dump();
    auto t2 = Clock::now();
    trace->store_image(f);
    trace->append({{"call_type", "bench"}, {"i", i}, {"text", r.text}});
    auto t3 = Clock::now();
    fit.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    body.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    line.push_back(std::chrono::duration<double, std::milli>(t3 - t2).count());
  }
  report("fit image 1024 -> 640 (PNG)", fit);
  report("request body (fit + base64 + JSON)", body);
  report("trace line + image file", line);
  std::filesystem::remove_all(dir);
  return 0;
}
