// episode_stats: reads steps.jsonl files and prints the per-step framework overhead (median, p99)
// with its breakdown (tools, waiting for the frame, model-client preparation, the rest), and the
// prompt size per step (median, max).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/cli.hpp"
#include "spacemind/record/episode_record.hpp"

static double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * v.size()))];
}

int main(int argc, char** argv) {
  std::vector<double> framework_ms, capture_ms, overhead_ms, tool_ms, observe_ms, client_ms, rest_ms, model_ms, prompt_bytes, image_bytes;
  int files = 0;
  const auto a = sm::cli::parse_or_exit(argc, argv, "episode_stats", {}, 100000, "STEPS.JSONL...");
  for (const auto& file : a.positional) {
    if (!std::filesystem::exists(file)) {
      std::fprintf(stderr, "episode_stats: cannot read %s\n", file.c_str());
      continue;
    }
    ++files;
    // a steps.jsonl, or an episode folder
    const auto path =
        std::filesystem::is_directory(file) ? std::filesystem::path(file) / sm::record::kStepsFile : std::filesystem::path(file);
    for (nlohmann::json& j : sm::record::read_jsonl(path).steps) {
      if (j["overhead_s"].is_number()) {
        const double o = j["overhead_s"].get<double>() * 1000;
        overhead_ms.push_back(o);
        double parts = 0;
        bool all = true;
        for (auto [key, v] :
             {std::pair{"overhead_tool_s", &tool_ms}, {"overhead_observe_s", &observe_ms}, {"overhead_client_s", &client_ms}}) {
          if (!j[key].is_number()) {
            all = false;
            continue;
          }
          v->push_back(j[key].get<double>() * 1000);
          parts += v->back();
        }
        if (all) rest_ms.push_back(o - parts);
        if (j["overhead_capture_s"].is_number()) {
          capture_ms.push_back(j["overhead_capture_s"].get<double>() * 1000);
          framework_ms.push_back(o - capture_ms.back());
        }
      }
      if (j["model_latency_s"].is_number()) model_ms.push_back(j["model_latency_s"].get<double>() * 1000);
      if (j["prompt_bytes"].is_number()) prompt_bytes.push_back(j["prompt_bytes"].get<double>());
      if (j["image_bytes"].is_number()) image_bytes.push_back(j["image_bytes"].get<double>());
    }
  }
  std::printf("episodes %d, steps %zu\n", files, prompt_bytes.size());
  std::printf("framework overhead per step (ms)   median %7.1f   p99 %7.1f   (n=%zu; goal <= 20 ms median)\n", pct(overhead_ms, 0.5),
              pct(overhead_ms, 0.99), overhead_ms.size());
  for (auto [name, v] : {std::pair{"executing the tools", &tool_ms},
                         {"  backend's capture (mostly in it)", &capture_ms},
                         {"waiting for frame + LiDAR", &observe_ms},
                         {"model client preparation", &client_ms},
                         {"memory, prompt, records", &rest_ms}})
    if (!v->empty()) std::printf("  %-32s median %7.1f   p99 %7.1f\n", name, pct(*v, 0.5), pct(*v, 0.99));
  if (!framework_ms.empty())
    std::printf("framework alone (minus capture)    median %7.1f   p99 %7.1f   (the simulator's render and encode removed)\n",
                pct(framework_ms, 0.5), pct(framework_ms, 0.99));
  std::printf("stand-in model time per step (ms)  median %7.1f   p99 %7.1f\n", pct(model_ms, 0.5), pct(model_ms, 0.99));
  std::printf("prompt text per step (bytes)       median %7.0f   max %7.0f\n", pct(prompt_bytes, 0.5), pct(prompt_bytes, 1.0));
  std::printf("camera frame per step (PNG bytes)  median %7.0f   max %7.0f\n", pct(image_bytes, 0.5), pct(image_bytes, 1.0));
  return files ? 0 : 1;
}
