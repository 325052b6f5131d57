// Bus benchmark, Fast DDS through SpaceMind's bus API, two processes (this one and sm-bus-echo):
//   round-trip latency median/p99 for 64 B and 1 MiB, throughput in Hz for 640x480x3 and 1920x1080x3.
//   bus_bench [--profile FILE.xml] [--label NAME] [--seconds S]
// The profile defaults to deployment/profiles/fastdds_loopback.xml (the shipped tuned profile on
// loopback). bench/run_bus_bench.sh runs this and the Cyclone DDS counterpart with tuned and
// untuned settings.
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "bench_util.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/core/bus.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using sm::bus::QosPreset;

namespace {

// Throughput runs use reliable keep-all depth 8 so the writer is flow-controlled by the reader
// (a keep-last writer running flat out only measures how fast it can overwrite its own history).
constexpr int kThroughputDepth = 8;

struct Config {
  std::string profile;
  std::string label = "fastdds";
  double seconds = 5;
  int domain = 0;
};

sm::Image frame(std::size_t bytes, uint32_t w, uint32_t h) {
  sm::Image img;
  img.width(w);
  img.height(h);
  img.encoding("rgb8");
  img.step(w * 3);
  img.data().assign(bytes, 0x5a);
  return img;
}

std::unique_ptr<sm::test::Subprocess> helper(const Config& c, const std::string& prefix, QosPreset q, const std::string& mode) {
  std::vector<std::string> argv{sm::test::bus_echo_exe(),
                                "--domain",
                                std::to_string(c.domain),
                                "--prefix",
                                prefix,
                                "--qos",
                                sm::bus::to_string(q),
                                "--profile",
                                c.profile,
                                "--mode",
                                mode};
  if (mode == "sink") argv.insert(argv.end(), {"--keep-all", std::to_string(kThroughputDepth)});
  auto p = std::make_unique<sm::test::Subprocess>(argv, std::map<std::string, std::string>{{"FASTRTPS_DEFAULT_PROFILES_FILE", c.profile}});
  if (!p->wait_for_output("ready", 20s)) {
    std::fprintf(stderr, "helper did not become ready:\n%s\n", p->output().c_str());
    std::exit(1);
  }
  return p;
}

void rtt(const Config& c, sm::bus::Participant& p, std::size_t bytes, int iterations, QosPreset q, const char* what) {
  const std::string prefix = std::string("sm/bench/rtt") + what;
  sm::bus::Writer<sm::Image> ping(p, prefix + "/ping", q);
  sm::bus::Reader<sm::Image> pong(p, prefix + "/pong", q);
  auto echo = helper(c, prefix, q, "echo");
  if (!ping.wait_for_match(1, 10s) || !pong.wait_for_match(1, 10s)) {
    std::fprintf(stderr, "no match for %s\n", prefix.c_str());
    std::exit(1);
  }
  sm::Image img = frame(bytes, static_cast<uint32_t>(bytes), 1);
  std::vector<double> us;
  const int warmup = 50;
  for (int i = 0; i < warmup + iterations; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    img.header().stamp_ns(0);
    ping.write(img);
    auto back = pong.take_wait(2s);
    auto t1 = std::chrono::steady_clock::now();
    if (!back) {
      std::fprintf(stderr, "lost a round trip at %d\n", i);
      continue;
    }
    if (i >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  sm::bench::print_rtt(c.label, what, sm::bench::summarize(us));
}

void throughput(const Config& c, sm::bus::Participant& p, uint32_t w, uint32_t h, const char* what) {
  const std::string prefix = std::string("sm/bench/rate") + what;
  sm::bus::Writer<sm::Image> out(p, prefix + "/ping", sm::bus::QosSpec{true, false, kThroughputDepth, true});
  auto sink = helper(c, prefix, QosPreset::BulkImage, "sink");
  if (!out.wait_for_match(1, 10s)) std::exit(1);
  sm::Image img = frame(static_cast<std::size_t>(w) * h * 3, w, h);
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(c.seconds);
  while (std::chrono::steady_clock::now() < end) {
    img.header().stamp_ns(0);
    out.write(img);  // false = history full past the blocking time: the loop simply tries again
  }
  // Let what is in flight land (the sink times first and last arrival itself), then ask for its count.
  std::this_thread::sleep_for(500ms);
  sink->signal(SIGTERM);
  sink->wait_exit(10s);
  std::istringstream in(sink->output().substr(sink->output().find("received")));
  std::string word;
  unsigned long long n = 0, first = 0, last = 0;
  in >> word >> n >> first >> last;
  double secs = n > 1 ? (last - first) / 1e9 : 0;
  sm::bench::print_rate(c.label, what, secs > 0 ? (n - 1) / secs : 0, n, secs);
}

}  // namespace

int main(int argc, char** argv) {
  Config c;
  c.profile = sm::test::profiles_dir() + "/fastdds_loopback.xml";
  const auto a = sm::cli::parse_or_exit(argc, argv, "bus_bench",
                                        {{"profile", "FILE", "Fast DDS profile [loopback]"},
                                         {"label", "TEXT", "names the figures"},
                                         sm::cli::Option::Number("seconds", "S", "each throughput run", 0.1, 3600, std::nullopt, "s")});
  c.profile = a.get("profile", c.profile);
  c.label = a.get("label", c.label);
  if (a.has("seconds")) c.seconds = a.number("seconds");
  c.domain = sm::test::unique_domain();
  ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", c.profile.c_str(), 1);
  sm::bus::Participant p({c.domain, "bench", c.profile});
  rtt(c, p, 64, 2000, QosPreset::Command, "64B");
  rtt(c, p, 1 << 20, 500, QosPreset::BulkImage, "1MiB");
  throughput(c, p, 640, 480, "640x480x3");
  throughput(c, p, 1920, 1080, "1920x1080x3");
  return 0;
}
