// Tool latency through the whole path: MCP tools/call on DDS -> tools.Tools (profile, routing) ->
// the backend's handler -> reply, with a real 1024x1024 simulator frame in perception. Median/p99.
//   tools_bench [--calls N]
#include <cstdio>
#include <cstdlib>

#include "bench_util.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/sim/simulator.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;

int main(int argc, char** argv) {
  int calls = 50;
  const auto a = sm::cli::parse_or_exit(argc, argv, "tools_bench", {sm::cli::Option::Int("calls", "N", "calls per tool", 1, 1000000, 50)});
  calls = static_cast<int>(a.integer("calls", 50));
  sm::codec::keep_large_buffers_in_heap();
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  sm::bus::Participant flight({domain, "flight", ""}), agent({domain, "agent", ""});
  std::vector<std::unique_ptr<sm::Component>> comps;
  for (auto [type, name] : {std::pair{"perception.Perception", "perception"}, std::pair{"knowledge.Knowledge", "knowledge"},
                            std::pair{"tools.Tools", "tools"}}) {
    const auto* e = sm::Registry::instance().find(type);
    sm::Params p(e->info.params);
    p.load(std::string(type) == "tools.Tools"
               ? std::map<std::string, std::string>{{"tool_profile", "oracle_full"}, {"backends", "perception,knowledge"}}
               : std::map<std::string, std::string>{});
    auto c = e->factory(sm::Context{&flight, name, "bench", std::move(p), {}});
    c->start();
    c->configure();
    c->activate();
    comps.push_back(std::move(c));
  }
  // One 1024x1024 frame of CAPSTONE at 4 m, as gateway_redis publishes it.
  auto models = sm::sim::load_satellites(sm::sim::default_satellites_file());
  sm::sim::SimConfig cfg;
  cfg.initial.position = sm::sim::Vec3(-5, 0, 0);
  sm::sim::Simulator s(*sm::sim::find_model(models, "CAPSTONE"), cfg);
  auto cap = s.capture(sm::bus::now_ns());
  sm::bus::Writer<sm::Image> img_w(agent, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  sm::bus::Writer<sm::Segmentation> seg_w(agent, sm::topics::kSegmentation, sm::bus::QosPreset::BulkImage);
  sm::bus::Writer<sm::Lidar> lidar_w(agent, sm::topics::kLidar, sm::bus::QosPreset::State);
  sm::bus::Reader<sm::TargetEstimate> est(agent, sm::topics::kTargetEstimate, sm::bus::QosPreset::Sensor);
  img_w.wait_for_match(1, 10s);
  seg_w.wait_for_match(1, 10s);
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(agent, sm::topics::kToolService);
  client.wait_for_service(10s);
  // lidar_info is in no shipped profile (the LiDAR reaches the model as passive text): ask perception directly.
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> perception(agent, sm::topics::tool_backend_service("perception"));
  perception.wait_for_service(10s);
  sm::Lidar l;
  l.xyz(cap.lidar.xyz);
  lidar_w.write(l);
  sm::Segmentation seg;
  seg.encoding("png"), seg.width(1024), seg.height(1024);
  seg.data(sm::codec::encode_png(cap.segmentation.pixels.data(), 1024, 1024, 3));
  seg.header().stamp_ns(cap.stamp_ns);
  seg_w.write(seg);
  sm::Image img;
  img.encoding("png"), img.width(1024), img.height(1024);
  img.data(sm::codec::encode_png(cap.rgb.pixels.data(), 1024, 1024, 3));
  img.header().stamp_ns(cap.stamp_ns);
  img_w.write(img);
  est.take_wait(10s);  // perception has the frame
  const std::vector<std::pair<std::string, json>> tools = {
      {"image_bright", json::object()},
      {"lidar_info", json::object()},
      {"image_crop", {{"x1", 312}, {"y1", 312}, {"x2", 712}, {"y2", 712}}},
      {"image_zoom", {{"scale", 2.0}}},
      {"image_zoom", {{"scale", 0.5}}},
      {"part_segmentation", json::object()},
      {"knowledge_base", json::object()},
      {"execute_code", {{"code", "return math.sqrt(3^2 + 4^2)"}}},
  };
  std::printf(
      "tool latency, MCP tools/call over DDS through tools.Tools (lidar_info: to perception directly), "
      "1024x1024 frame (n=%d each):\n",
      calls);
  for (const auto& [name, args] : tools) {
    std::vector<double> us;
    bool ok = true;
    for (int i = 0; i < calls + 3; ++i) {
      sm::ToolRequest r;
      r.mcp_json(json{{"method", "tools/call"}, {"params", {{"name", name}, {"arguments", args}}}}.dump());
      auto t0 = std::chrono::steady_clock::now();
      auto rep = (name == "lidar_info" ? perception : client).call(r, 10s);
      auto t1 = std::chrono::steady_clock::now();
      ok = ok && rep && json::parse(rep->mcp_json()).value("isError", true) == false;
      if (i >= 3) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    auto st = sm::bench::summarize(us);
    std::printf("  %-18s %-28s median %7.2f ms  p99 %7.2f ms%s\n", name.c_str(), args.dump().c_str(), st.median_us / 1000, st.p99_us / 1000,
                ok ? "" : "  (ERRORS)");
  }
  for (auto& c : comps) c->stop();
  return 0;
}
