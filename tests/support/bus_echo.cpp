// sm-bus-echo: a separate process that echoes sm::Image samples from <prefix>/ping to <prefix>/pong
// with a chosen QoS preset. Used by the bus tests (so samples really cross a process boundary and a
// transport) and by the bus benchmark. Prints "ready" once both directions have matched.
//   sm-bus-echo --domain N --prefix TOPIC --qos sensor|state|command|bulk_image|telemetry [--profile FILE]
//               [--mode echo|sink] [--keep-all DEPTH]
// In sink mode it only counts what arrives on <prefix>/ping and, on SIGTERM, prints
// "received N first_ns LAST_ns" (receive times of the first and last sample).
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "spacemind/core/bus.hpp"

namespace {
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

bool parse_qos(const std::string& s, sm::bus::QosPreset* out) {
  using Q = sm::bus::QosPreset;
  for (Q q : {Q::Sensor, Q::State, Q::Command, Q::BulkImage, Q::Telemetry})
    if (s == sm::bus::to_string(q)) {
      *out = q;
      return true;
    }
  return false;
}
}  // namespace

int main(int argc, char** argv) {
  int domain = 0;
  std::string prefix = "sm/test/echo", profile;
  sm::bus::QosPreset qos = sm::bus::QosPreset::Command;
  std::string mode = "echo";
  int keep_all_depth = 0;  // > 0: override the preset with reliable keep-all of this depth (benchmarks)
  if (argc == 2 && std::string(argv[1]) == "--help") {
    std::puts(
        "usage: sm-bus-echo --domain N [--prefix TOPIC] [--profile FILE] [--mode echo|sink] [--qos PRESET] [--keep-all DEPTH]\n"
        "  a test helper: echoes samples back across a transport (tests and benchmarks)");
    return 0;
  }
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i], v = argv[i + 1];
    if (k == "--domain")
      domain = std::atoi(v.c_str());
    else if (k == "--prefix")
      prefix = v;
    else if (k == "--profile")
      profile = v;
    else if (k == "--mode")
      mode = v;
    else if (k == "--keep-all")
      keep_all_depth = std::atoi(v.c_str());
    else if (k == "--qos") {
      if (!parse_qos(v, &qos)) {
        std::fprintf(stderr, "unknown qos '%s'\n", v.c_str());
        return 64;
      }
    }
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  sm::bus::Participant p({domain, "bus-echo", profile});
  if (mode == "sink") {
    std::atomic<std::uint64_t> received{0}, first_ns{0}, last_ns{0};
    sm::bus::QosSpec spec = sm::bus::qos_spec(qos);
    if (keep_all_depth > 0) spec = sm::bus::QosSpec{true, false, keep_all_depth, true};
    sm::bus::Reader<sm::Image> in(p, prefix + "/ping", spec, [&](const sm::Image&) {
      auto now = sm::bus::now_ns();
      if (received.fetch_add(1) == 0) first_ns = now;
      last_ns = now;
    });
    while (!g_stop && !in.wait_for_match(1, sm::bus::Millis(100))) {}
    if (!g_stop) {
      std::printf("ready\n");
      std::fflush(stdout);
    }
    while (!g_stop) pause();
    std::printf("received %llu %llu %llu\n", static_cast<unsigned long long>(received.load()),
                static_cast<unsigned long long>(first_ns.load()), static_cast<unsigned long long>(last_ns.load()));
    std::fflush(stdout);
    return 0;
  }
  sm::bus::Writer<sm::Image> out(p, prefix + "/pong", qos);
  sm::bus::Reader<sm::Image> in(p, prefix + "/ping", qos, [&](const sm::Image& img) {
    out.forward(img);  // unchanged: the sender measures round trips with its own stamp
  });
  while (!g_stop && !(out.wait_for_match(1, sm::bus::Millis(100)) && in.wait_for_match(1, sm::bus::Millis(100)))) {}
  if (!g_stop) {
    std::printf("ready\n");
    std::fflush(stdout);
  }
  while (!g_stop) pause();
  return 0;
}
