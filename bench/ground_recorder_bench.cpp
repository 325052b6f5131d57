// The flight recorder under a camera's load: a 10 Hz 1024x1024 rgb8 stream (3 MiB a frame) plus
// the telemetry of a deployment (heartbeats, events, telemetry points, frame notices, LiDAR,
// steps, the ledger), published by Fast DDS in this process and recorded by `sm-ground record` (a
// Cyclone DDS process) for --seconds. Afterwards the recording is read back and every sample's
// SampleHeader.seq is checked per writer: the figure is how many published samples are missing.
//
//   ground_recorder_bench [--seconds 60] [--rate-hz 10] [--size 1024] [--compression zstd|lz4|none]
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <thread>

#include "bench_util.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/mcap/mcap.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using sm::bus::QosPreset;

namespace {

// SampleHeader at the start of every one of our CDR messages: stamp_ns (u64), source (string), seq (u64).
bool header_of(const std::string& cdr, std::string& source, std::uint64_t& seq) {
  if (cdr.size() < 4 + 8 + 4) return false;
  const char* body = cdr.data() + 4;
  const std::size_t n = cdr.size() - 4;
  std::uint32_t len = 0;
  std::memcpy(&len, body + 8, 4);
  std::size_t off = 12 + len;
  off = (off + 7) & ~std::size_t(7);
  if (len == 0 || off + 8 > n) return false;
  source.assign(body + 12, len - 1);
  std::memcpy(&seq, body + off, 8);
  return true;
}

// Every message of a (possibly still growing) recording with its topic and header; a file that
// cannot be read yet is read as far as it goes.
void scan(const std::string& file, const std::function<void(const std::string&, const std::string&, std::uint64_t)>& fn) {
  try {
    sm::mcap::Reader r(file);
    sm::mcap::Message m;
    std::string source;
    std::uint64_t seq = 0;
    while (r.next(m))
      if (header_of(m.data, source, seq)) fn(r.channels().at(m.channel_id).topic, source, seq);
  } catch (const std::exception&) {}
}

}  // namespace

int main(int argc, char** argv) {
  static const std::vector<sm::cli::Option> options = {
      sm::cli::Option::Number("seconds", "S", "how long the stream runs", 1, 86400, 60, "s"),
      sm::cli::Option::Number("rate-hz", "HZ", "camera rate", 0.1, 1000, 10, "Hz"),
      sm::cli::Option::Int("size", "N", "frame width and height, pixels", 16, 8192, 1024),
      sm::cli::Option::Choice("compression", {"zstd", "lz4", "none"}, "the recorder's chunk compression", "zstd")};
  const auto p = sm::cli::parse_or_exit(argc, argv, "ground_recorder_bench", options);
  const double seconds = p.number("seconds", 60);
  const double rate = p.number("rate-hz", 10);
  const int size = static_cast<int>(p.integer("size", 1024));
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  char tmpl[] = "/tmp/sm-recorder-bench-XXXXXX";
  const std::string dir = ::mkdtemp(tmpl);

  sm::bus::Participant part({domain, "bench", ""});
  sm::bus::Writer<sm::Image> images(part, sm::topics::kImage, QosPreset::BulkImage, "gateway_redis");
  sm::bus::Writer<sm::FrameNotice> notices(part, sm::topics::kFrameNotice, QosPreset::Telemetry, "gateway_redis");
  sm::bus::Writer<sm::Lidar> lidar(part, sm::topics::kLidar, QosPreset::State, "gateway_redis");
  sm::bus::Writer<sm::Heartbeat> hb(part, sm::topics::kHeartbeat, QosPreset::Telemetry);
  sm::bus::Writer<sm::Event> events(part, sm::topics::kEvent, QosPreset::Telemetry, "health");
  sm::bus::Writer<sm::TelemetryPoint> telemetry(part, sm::topics::kTelemetry, QosPreset::Telemetry, "control");
  sm::bus::Writer<sm::StepRecord> steps(part, sm::topics::kStepRecord, QosPreset::Record, "agent");
  sm::bus::Writer<sm::DeltaVLedger> ledger(part, sm::topics::kDeltaVLedger, QosPreset::State, "control");

  sm::test::Subprocess rec({sm::test::binary_dir() + "/bin/sm-ground", "record", dir, "--domain", std::to_string(domain), "--compression",
                            p.get("compression", "zstd"), "--duration", std::to_string(seconds + 30)});
  if (!rec.wait_for_output("recording domain", std::chrono::seconds(20)) || !images.wait_for_match(1, std::chrono::seconds(20)) ||
      !steps.wait_for_match(1, std::chrono::seconds(20)) || !hb.wait_for_match(1, std::chrono::seconds(20))) {
    std::fprintf(stderr, "ground_recorder_bench: the recorder did not start or match:\n%s\n", rec.output().c_str());
    return 1;
  }
  std::map<std::string, std::uint64_t> published;  // topic -> samples
  const char* components[] = {"gateway_redis", "perception", "control", "knowledge", "tools",
                              "skill_gateway", "memory",     "agent",   "referee",   "health"};
  std::vector<std::unique_ptr<sm::bus::Writer<sm::Heartbeat>>> heartbeats;
  for (const char* c : components)
    heartbeats.push_back(std::make_unique<sm::bus::Writer<sm::Heartbeat>>(part, sm::topics::kHeartbeat, QosPreset::Telemetry, c));
  std::vector<uint8_t> pixels(static_cast<std::size_t>(size) * size * 3);
  std::uint64_t x = 0x9E3779B97F4A7C15ull;  // xorshift noise: frames that barely compress (the worst case)
  for (auto& px : pixels) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    px = static_cast<uint8_t>(x);
  }

  // A writer matched here may not be matched yet in the recorder, and a volatile reader never gets
  // what came before its match: every writer sends probes (source "probe-N", left out of the
  // figures) until the recording holds one from each, and only then does the measured stream start.
  std::vector<std::function<void(const std::string&)>> probes = {[&](const std::string& src) {
                                                                   sm::Image m;
                                                                   m.header().source(src);
                                                                   images.write(m);
                                                                 },
                                                                 [&](const std::string& src) {
                                                                   sm::FrameNotice m;
                                                                   m.header().source(src);
                                                                   notices.write(m);
                                                                 },
                                                                 [&](const std::string& src) {
                                                                   sm::Lidar m;
                                                                   m.header().source(src);
                                                                   lidar.write(m);
                                                                 },
                                                                 [&](const std::string& src) {
                                                                   sm::Event m;
                                                                   m.header().source(src);
                                                                   events.write(m);
                                                                 },
                                                                 [&](const std::string& src) {
                                                                   sm::TelemetryPoint m;
                                                                   m.header().source(src);
                                                                   telemetry.write(m);
                                                                 },
                                                                 [&](const std::string& src) {
                                                                   sm::StepRecord m;
                                                                   m.header().source(src);
                                                                   steps.write(m);
                                                                 },
                                                                 [&](const std::string& src) {
                                                                   sm::DeltaVLedger m;
                                                                   m.header().source(src);
                                                                   ledger.write(m);
                                                                 }};
  for (auto& w : heartbeats)
    probes.push_back([&w](const std::string& src) {
      sm::Heartbeat m;
      m.header().source(src);
      w->write(m);
    });
  std::string file;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".mcap") file = e.path().string();
  auto sources_in_file = [&] {
    std::set<std::string> out;
    scan(file, [&](const std::string&, const std::string& source, std::uint64_t) { out.insert(source); });
    return out;
  };
  const auto prime_by = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  for (std::set<std::string> seen; seen.size() < probes.size() && std::chrono::steady_clock::now() < prime_by;) {
    for (std::size_t i = 0; i < probes.size(); ++i)
      if (!seen.count("probe-" + std::to_string(i))) probes[i]("probe-" + std::to_string(i));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the probes' pace; the recorder flushes each second
    seen = sources_in_file();
    for (auto it = seen.begin(); it != seen.end();) it = it->rfind("probe-", 0) == 0 ? std::next(it) : seen.erase(it);
    if (seen.size() == probes.size()) break;
  }

  const auto t0 = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(1.0 / rate);
  std::uint64_t frame = 0;
  std::printf("ground_recorder_bench: %dx%d rgb8 at %.0f Hz (%.1f MiB/s of frames) plus telemetry, %.0f s, domain %d\n", size, size, rate,
              pixels.size() * rate / 1048576.0, seconds, domain);
  std::fflush(stdout);
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    std::this_thread::sleep_until(t0 +
                                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * frame));  // the camera's pace
    ++frame;
    sm::Image img;
    img.name(std::to_string(frame) + ".raw");
    img.width(size);
    img.height(size);
    img.encoding("rgb8");
    img.step(size * 3);
    pixels[frame % pixels.size()] ^= 0xFF;
    img.data(pixels);
    images.write(img), ++published[sm::topics::kImage];
    sm::FrameNotice n;
    n.name(img.name());
    notices.write(n), ++published[sm::topics::kFrameNotice];
    sm::Lidar l;
    l.xyz(std::vector<float>(900, 1.5f));
    l.total_points(300);
    lidar.write(l), ++published[sm::topics::kLidar];
    for (int k = 0; k < 5; ++k) {
      sm::TelemetryPoint t;
      t.name("control.delta_v_used");
      t.value(frame * 0.1);
      t.unit("m");
      telemetry.write(t), ++published[sm::topics::kTelemetry];
    }
    if (frame % static_cast<std::uint64_t>(rate) == 0) {  // once a second
      for (auto& w : heartbeats) {
        sm::Heartbeat h;
        h.component_type("bench");
        h.uptime_s(frame / rate);
        w->write(h), ++published[sm::topics::kHeartbeat];
      }
      sm::Event e;
      e.id("bench_tick");
      e.message("a second of load");
      events.write(e), ++published[sm::topics::kEvent];
      sm::StepRecord s;
      s.episode_id("bench");
      s.step(static_cast<uint32_t>(frame / rate));
      s.tool("move_forward");
      s.arguments_json("{\"distance_m\": 1}");
      s.reasoning(std::string(400, 'r'));
      steps.write(s), ++published[sm::topics::kStepRecord];
      sm::DeltaVLedger d;
      d.unit("m");
      d.used(frame * 0.1);
      ledger.write(d), ++published[sm::topics::kDeltaVLedger];
    }
  }
  const double sent_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // the recorder has everything once its file holds the last image: then stop it
  auto recorded = [&](const std::string& topic) {
    std::uint64_t n = 0;
    scan(file, [&](const std::string& t, const std::string& source, std::uint64_t) { n += t == topic && source.rfind("probe-", 0) != 0; });
    return n;
  };
  const auto drain_by = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (recorded(sm::topics::kImage) < published[sm::topics::kImage] && std::chrono::steady_clock::now() < drain_by)
    std::this_thread::sleep_for(std::chrono::seconds(2));  // polling the file (a full read), bounded
  rec.signal(SIGINT);
  rec.wait_exit(std::chrono::seconds(60));

  // every writer's sequence numbers, per topic
  std::map<std::string, std::map<std::string, std::set<std::uint64_t>>> seen;  // topic -> source -> seqs
  std::vector<double> latency_ms;
  sm::mcap::Reader r(file);
  sm::mcap::Message m;
  while (r.next(m)) {
    const auto& ch = r.channels().at(m.channel_id);
    if (ch.topic.rfind("sm/", 0) != 0) continue;  // the ROS 2 image copy
    std::string source;
    std::uint64_t seq = 0;
    if (header_of(m.data, source, seq) && source.rfind("probe-", 0) != 0) seen[ch.topic][source].insert(seq);
    if (ch.topic == sm::topics::kImage && m.log_time_ns >= m.publish_time_ns)
      latency_ms.push_back((m.log_time_ns - m.publish_time_ns) / 1e6);
  }
  std::uint64_t lost_total = 0;
  std::printf("%-24s %10s %10s %8s\n", "topic", "published", "recorded", "lost");
  for (const auto& [topic, n] : published) {
    std::uint64_t got = 0;
    for (const auto& [src, seqs] : seen[topic]) got += seqs.size();
    const std::uint64_t lost = n > got ? n - got : 0;
    lost_total += lost;
    std::printf("%-24s %10llu %10llu %8llu\n", topic.c_str(), static_cast<unsigned long long>(n), static_cast<unsigned long long>(got),
                static_cast<unsigned long long>(lost));
  }
  auto lat = sm::bench::summarize([&] {
    std::vector<double> us;
    for (double ms : latency_ms) us.push_back(ms * 1000);
    return us;
  }());
  const auto bytes = fs::file_size(file);
  std::printf("published for %.1f s; %llu samples lost (by sequence numbers); file %.1f MiB (%.1f MiB/s written)\n", sent_s,
              static_cast<unsigned long long>(lost_total), bytes / 1048576.0, bytes / 1048576.0 / sent_s);
  std::printf("frame latency publish -> recorder: median %.2f ms, p99 %.2f ms (n=%zu)\n", lat.median_us / 1000, lat.p99_us / 1000, lat.n);
  const std::string out = rec.output();
  const auto at = out.find("sm-ground: recorded");
  std::printf("recorder: %s", at == std::string::npos ? out.c_str() : out.substr(at).c_str());
  fs::remove_all(dir);
  return lost_total == 0 ? 0 : 2;
}
