// The bus benchmark's Cyclone DDS counterpart (C API, idlc types), same method and sizes as
// bus_bench: two processes (this one re-executed as pong/sink), reliable volatile keep-last QoS.
//   bus_bench_cyclone [--label NAME] [--seconds S]          transport from $CYCLONEDDS_URI
#include <dds/dds.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <thread>

#include "bench_util.hpp"
#include "spacemind/cli.hpp"
#include "support/test_support.hpp"

extern "C" {
#include <smtypes_c/Sensors.h>
}

using namespace std::chrono_literals;

namespace {
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct Endpoints {
  dds_entity_t participant, writer = 0, reader = 0;
};

dds_entity_t topic(dds_entity_t pp, const std::string& name) {
  dds_entity_t t = dds_create_topic(pp, &sm_Image_desc, name.c_str(), nullptr, nullptr);
  if (t < 0) {
    std::fprintf(stderr, "topic %s: %s\n", name.c_str(), dds_strretcode(-t));
    std::exit(1);
  }
  return t;
}

// depth < 0: keep-all with -depth samples (throughput runs), else keep-last depth.
dds_qos_t* qos(int depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  if (depth < 0) {
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
    dds_qset_resource_limits(q, -depth, DDS_LENGTH_UNLIMITED, -depth);
  } else {
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  }
  return q;
}

Endpoints open(int domain, const std::string& out, const std::string& in, int depth) {
  Endpoints e;
  e.participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  if (e.participant < 0) {
    std::fprintf(stderr, "participant: %s\n", dds_strretcode(-e.participant));
    std::exit(1);
  }
  dds_qos_t* q = qos(depth);
  if (!out.empty()) e.writer = dds_create_writer(e.participant, topic(e.participant, out), q, nullptr);
  if (!in.empty()) e.reader = dds_create_reader(e.participant, topic(e.participant, in), q, nullptr);
  dds_delete_qos(q);
  return e;
}

bool wait_matched(const Endpoints& e, std::chrono::milliseconds timeout) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline && !g_stop) {
    bool ok = true;
    if (e.writer) {
      dds_publication_matched_status_t s;
      dds_get_publication_matched_status(e.writer, &s);
      ok = ok && s.current_count > 0;
    }
    if (e.reader) {
      dds_subscription_matched_status_t s;
      dds_get_subscription_matched_status(e.reader, &s);
      ok = ok && s.current_count > 0;
    }
    if (ok) return true;
    std::this_thread::sleep_for(10ms);  // polling the match status; Cyclone has no blocking wait for it
  }
  return false;
}

// Blocks until one sample is taken (returns true) or timeout. With out != 0 it is written back.
bool take_one(dds_entity_t reader, dds_entity_t waitset, dds_duration_t timeout, dds_entity_t echo_to) {
  void* samples[1] = {nullptr};
  dds_sample_info_t info[1];
  for (;;) {
    int n = dds_take(reader, samples, info, 1, 1);
    if (n > 0) {
      bool valid = info[0].valid_data;
      if (valid && echo_to) dds_write(echo_to, samples[0]);
      dds_return_loan(reader, samples, n);
      if (valid) return true;
      continue;
    }
    if (dds_waitset_wait(waitset, nullptr, 0, timeout) <= 0) return false;
  }
}

dds_entity_t waitset_for(const Endpoints& e) {
  dds_entity_t ws = dds_create_waitset(e.participant);
  dds_entity_t cond = dds_create_readcondition(e.reader, DDS_ANY_STATE);
  dds_waitset_attach(ws, cond, e.reader);
  return ws;
}

int run_pong(int domain, const std::string& prefix) {
  Endpoints e = open(domain, prefix + "/pong", prefix + "/ping", 32);
  if (!wait_matched(e, 20s)) return 1;
  std::printf("ready\n");
  std::fflush(stdout);
  dds_entity_t ws = waitset_for(e);
  while (!g_stop) take_one(e.reader, ws, DDS_MSECS(200), e.writer);
  dds_delete(e.participant);
  return 0;
}

int run_sink(int domain, const std::string& prefix) {
  Endpoints e = open(domain, "", prefix + "/ping", -8);
  if (!wait_matched(e, 20s)) return 1;
  std::printf("ready\n");
  std::fflush(stdout);
  dds_entity_t ws = waitset_for(e);
  unsigned long long n = 0, first = 0, last = 0;
  while (!g_stop) {
    if (take_one(e.reader, ws, DDS_MSECS(200), 0)) {
      last = static_cast<unsigned long long>(dds_time());
      if (n++ == 0) first = last;
    }
  }
  std::printf("received %llu %llu %llu\n", n, first, last);
  std::fflush(stdout);
  dds_delete(e.participant);
  return 0;
}

sm_Image make_frame(std::vector<uint8_t>& buf, uint32_t w, uint32_t h) {
  sm_Image img{};
  img.header.source = const_cast<char*>("bench");
  img.name = const_cast<char*>("");
  img.encoding = const_cast<char*>("rgb8");
  img.width = w;
  img.height = h;
  img.step = w * 3;
  img.data._length = img.data._maximum = static_cast<uint32_t>(buf.size());
  img.data._buffer = buf.data();
  img.data._release = false;
  return img;
}

std::string self() {
  char b[PATH_MAX];
  ssize_t n = readlink("/proc/self/exe", b, sizeof b - 1);
  b[n > 0 ? n : 0] = 0;
  return b;
}

std::unique_ptr<sm::test::Subprocess> helper(int domain, const std::string& role, const std::string& prefix) {
  auto p = std::make_unique<sm::test::Subprocess>(
      std::vector<std::string>{self(), "--role", role, "--domain", std::to_string(domain), "--prefix", prefix});
  if (!p->wait_for_output("ready", 20s)) {
    std::fprintf(stderr, "helper not ready:\n%s\n", p->output().c_str());
    std::exit(1);
  }
  return p;
}

void rtt(const std::string& label, int domain, std::size_t bytes, int iterations, const char* what) {
  const std::string prefix = std::string("sm/bench/crtt") + what;
  Endpoints e = open(domain, prefix + "/ping", prefix + "/pong", 32);
  auto pong = helper(domain, "pong", prefix);
  if (!wait_matched(e, 20s)) std::exit(1);
  dds_entity_t ws = waitset_for(e);
  std::vector<uint8_t> buf(bytes, 0x5a);
  sm_Image img = make_frame(buf, static_cast<uint32_t>(bytes), 1);
  std::vector<double> us;
  for (int i = 0; i < 50 + iterations; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    img.header.seq = static_cast<uint64_t>(i);
    dds_write(e.writer, &img);
    bool ok = take_one(e.reader, ws, DDS_SECS(2), 0);
    auto t1 = std::chrono::steady_clock::now();
    if (ok && i >= 50) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  sm::bench::print_rtt(label, what, sm::bench::summarize(us));
  dds_delete(e.participant);
}

void throughput(const std::string& label, int domain, double seconds, uint32_t w, uint32_t h, const char* what) {
  const std::string prefix = std::string("sm/bench/crate") + what;
  Endpoints e = open(domain, prefix + "/ping", "", -8);  // same keep-all depth 8 as bus_bench
  auto sink = helper(domain, "sink", prefix);
  if (!wait_matched(e, 20s)) std::exit(1);
  std::vector<uint8_t> buf(static_cast<std::size_t>(w) * h * 3, 0x5a);
  sm_Image img = make_frame(buf, w, h);
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  uint64_t seq = 0;
  while (std::chrono::steady_clock::now() < end) {
    img.header.seq = ++seq;
    dds_write(e.writer, &img);
  }
  std::this_thread::sleep_for(500ms);  // let what is in flight land; the sink times arrivals itself
  sink->signal(SIGTERM);
  sink->wait_exit(10s);
  std::string out = sink->output();
  std::istringstream in(out.substr(out.find("received")));
  std::string word;
  unsigned long long n = 0, first = 0, last = 0;
  in >> word >> n >> first >> last;
  double secs = n > 1 ? (last - first) / 1e9 : 0;
  sm::bench::print_rate(label, what, secs > 0 ? (n - 1) / secs : 0, n, secs);
  dds_delete(e.participant);
}

}  // namespace

int main(int argc, char** argv) {
  std::string role, prefix, label = "cyclonedds";
  int domain = -1;
  double seconds = 5;
  const auto a = sm::cli::parse_or_exit(argc, argv, "bus_bench_cyclone",
                                        {{"role", "pong|sink", "serve the other side of a run (else: run the figures)"},
                                         sm::cli::Option::Int("domain", "N", "DDS domain", 0, 232),
                                         {"prefix", "TOPIC", "topic prefix"},
                                         {"label", "TEXT", "names the figures"},
                                         sm::cli::Option::Number("seconds", "S", "each throughput run", 0.1, 3600, std::nullopt, "s")});
  role = a.get("role", role);
  if (a.has("domain")) domain = static_cast<int>(a.integer("domain"));
  prefix = a.get("prefix", prefix);
  label = a.get("label", label);
  if (a.has("seconds")) seconds = a.number("seconds");
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  if (role == "pong") return run_pong(domain, prefix);
  if (role == "sink") return run_sink(domain, prefix);
  if (!std::getenv("CYCLONEDDS_URI"))
    ::setenv("CYCLONEDDS_URI", ("file://" + sm::test::profiles_dir() + "/cyclonedds_loopback.xml").c_str(), 1);
  domain = sm::test::unique_domain();
  rtt(label, domain, 64, 2000, "64B");
  rtt(label, domain, 1 << 20, 500, "1MiB");
  throughput(label, domain, seconds, 640, 480, "640x480x3");
  throughput(label, domain, seconds, 1920, 1080, "1920x1080x3");
  return 0;
}
