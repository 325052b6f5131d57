// sm-ground: the ground segment in one program, on Cyclone DDS (the ground vendor) from the same IDL
// as the flight side.
//
//   sm-ground console [--domain N] [--port P] [--bind ADDR] [--token T] [--record DIR] [--campaign DIR] ...
//       the web console (and, with --record, the flight recorder beside it); prints its URL
//   sm-ground record DIR [--domain N] [--duration S] [--split-mib N] [--split-episode] [--compression C]
//       the flight recorder alone; prints what it wrote and what was lost
//   sm-ground replay FILE [--domain N] [--rate X] [--wait-readers S]
//       publishes a recording back onto a domain
// Transport: $CYCLONEDDS_URI (deployment/profiles/cyclonedds_loopback.xml for one machine).
#include <malloc.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <thread>

#include "capture.hpp"
#include "commander.hpp"
#include "console_state.hpp"
#include "recorder.hpp"
#include "replay.hpp"
#include "spacemind/cli.hpp"
#include "web_server.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

using sm::cli::Option;

const std::vector<Option> kCommon = {Option::Int("domain", "N", "DDS domain (else $SPACEMIND_DOMAIN_ID, else 0)", 0, 232)};
const std::vector<Option> kRecord = {
    Option::Number("split-mib", "N", "start a new file when one reaches N MiB (0: never)", 0, 1e7, 0, "MiB"),
    {"split-episode", "", "start a new file for each episode"},
    Option::Choice("compression", {"zstd", "lz4", "none"}, "chunk compression", "zstd"),
    {"no-foxglove-images", "", "camera frames only as sm::Image (no ROS 2 image copy)"}};

std::vector<Option> join(std::initializer_list<std::vector<Option>> parts) {
  std::vector<Option> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

int domain_of(const sm::cli::Parsed& p) {
  return static_cast<int>(p.has("domain") ? p.integer("domain") : sm::cli::env_integer("SPACEMIND_DOMAIN_ID", 0, 232, 0));
}

std::string random_token() {
  std::random_device rd;
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 32; ++i) t += hex[rd() % 16];
  return t;
}

sm::ground::RecorderOptions recorder_options(const sm::cli::Parsed& p, const std::string& dir) {
  sm::ground::RecorderOptions o;
  o.dir = dir;
  o.split_bytes = static_cast<std::uint64_t>(p.number("split-mib", 0) * 1024 * 1024);
  o.split_per_episode = p.has("split-episode");
  o.foxglove_images = !p.has("no-foxglove-images");
  const std::string c = p.get("compression", "zstd");
  if (c == "zstd")
    o.compression = sm::mcap::Compression::Zstd;
  else if (c == "lz4")
    o.compression = sm::mcap::Compression::Lz4;
  else if (c == "none")
    o.compression = sm::mcap::Compression::None;
  else
    throw std::invalid_argument("--compression: zstd, lz4 or none, not '" + c + "'");
  return o;
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

// Ticks the recorder and the command timeouts until a signal or the duration.
void run_until_stopped(double duration_s, sm::ground::Recorder* recorder, sm::ground::ConsoleState* state) {
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop) {
    if (duration_s > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration_s) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the tick period
    if (recorder) recorder->tick();
    if (state) {
      state->expire_commands();
      state->watch_link();
    }
  }
}

int console_main(int argc, char** argv) {
  const auto options = join({kCommon,
                             {Option::Int("port", "P", "HTTP port on the bind address (0: any free one)", 0, 65535, 8765),
                              {"bind", "ADDR", "listen address [127.0.0.1]"},
                              {"token", "T", "command token [$SPACEMIND_GROUND_TOKEN, else a random one]"},
                              {"record", "DIR", "also record everything into MCAP files in DIR"},
                              {"campaign", "DIR", "a campaign's output folder (its results.sqlite) for the campaign page"},
                              {"url-file", "FILE", "write the console's URL (with the token) into FILE"}},
                             kRecord});
  const auto p = sm::cli::parse_or_exit(argc, argv, "sm-ground console", options);
  const int domain = domain_of(p);
  const char* env_token = std::getenv("SPACEMIND_GROUND_TOKEN");
  const std::string token = p.get("token", env_token && *env_token ? env_token : random_token());

  std::unique_ptr<sm::ground::Recorder> recorder;
  if (p.has("record")) recorder = std::make_unique<sm::ground::Recorder>(recorder_options(p, p.get("record")));
  sm::ground::ConsoleOptions co;
  co.domain = domain;
  co.recording = p.get("record", "");
  co.campaign = p.has("campaign");
  co.requester = "sm-ground console";
  sm::ground::ConsoleState state(co);
  std::vector<sm::ground::Capture::Sink> sinks = {[&](const sm::ground::CapturedSample& s) { state.on_sample(s); }};
  if (recorder) sinks.push_back([&](const sm::ground::CapturedSample& s) { recorder->on_sample(s); });
  sm::ground::Capture capture(domain, sinks);
  sm::ground::Commander commander(capture.participant(), state, co.requester);
  sm::ground::WebOptions wo;
  wo.bind = p.get("bind", "127.0.0.1");
  wo.port = static_cast<int>(p.integer("port", 8765));
  wo.token = token;
  wo.campaign_dir = p.get("campaign", "");
  sm::ground::WebServer web(wo, state, &commander);
  web.start();
  capture.start();
  const std::string url = web.url() + "#token=" + token;
  if (p.has("url-file")) {  // whole or absent: whoever waits for it reads a complete line
    const std::string f = p.get("url-file"), tmp = f + ".tmp";
    std::ofstream(tmp) << url << "\n";
    std::rename(tmp.c_str(), f.c_str());
  }
  std::printf("sm-ground: console on domain %d (Cyclone DDS): %s\n", domain, url.c_str());
  if (recorder) std::printf("sm-ground: recording into %s\n", p.get("record").c_str());
  std::fflush(stdout);
  run_until_stopped(0, recorder.get(), &state);
  capture.stop();
  web.stop();
  if (recorder) {
    recorder->close();
    const auto st = recorder->stats();
    std::printf("sm-ground: recorded %llu messages, %.1f MiB in %llu file(s)%s%s\n", static_cast<unsigned long long>(st.messages),
                st.bytes / 1048576.0, static_cast<unsigned long long>(st.files),
                recorder->error().empty() ? "" : "; stopped by: ", recorder->error().c_str());
  }
  return 0;
}

int record_main(int argc, char** argv) {
  const auto options = join({kCommon, {Option::Number("duration", "S", "stop after S seconds (0: at a signal)", 0, 1e8, 0, "s")}, kRecord});
  const auto p = sm::cli::parse_or_exit(argc, argv, "sm-ground record", options, 1, "DIR");
  if (p.positional.empty()) {
    std::fprintf(stderr, "sm-ground record: which folder? (sm-ground record DIR)\n");
    return 64;
  }
  const int domain = domain_of(p);
  sm::ground::Recorder recorder(recorder_options(p, p.positional[0]));
  sm::ground::Capture capture(domain, {[&](const sm::ground::CapturedSample& s) { recorder.on_sample(s); }});
  const double cpu0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  capture.start();
  std::printf("sm-ground: recording domain %d into %s\n", domain, p.positional[0].c_str());
  std::fflush(stdout);
  run_until_stopped(p.number("duration", 0), &recorder, nullptr);
  capture.stop();
  recorder.close();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto st = recorder.stats();
  std::uint64_t lost = 0;
  for (auto l : capture.lost()) lost += l;
  std::printf(
      "sm-ground: recorded %llu messages, %.1f MiB in %llu file(s), %.1f MiB/s, cpu %.1f%% of one core, %llu lost by the readers%s%s\n",
      static_cast<unsigned long long>(st.messages), st.bytes / 1048576.0, static_cast<unsigned long long>(st.files),
      st.bytes / 1048576.0 / wall, 100.0 * (cpu_seconds() - cpu0) / wall, static_cast<unsigned long long>(lost),
      recorder.error().empty() ? "" : "; stopped by: ", recorder.error().c_str());
  return recorder.error().empty() ? 0 : 1;
}

int replay_main(int argc, char** argv) {
  const auto options = join(
      {kCommon,
       {Option::Number("rate", "X", "speed: 2 is twice as fast, 0 as fast as possible", 0, 1000, 1),
        Option::Number("wait-readers", "S", "first wait up to S s for a reader on every topic (a console)", 0, 3600, 0, "s"),
        Option::Number("linger", "S", "afterwards keep the recording's last state on the bus for late subscribers", 0, 3600, 2, "s")}});
  const auto p = sm::cli::parse_or_exit(argc, argv, "sm-ground replay", options, 1, "FILE");
  if (p.positional.empty()) {
    std::fprintf(stderr, "sm-ground replay: which recording? (sm-ground replay FILE)\n");
    return 64;
  }
  sm::ground::ReplayOptions o;
  o.file = p.positional[0];
  o.domain = domain_of(p);
  o.rate = p.number("rate", 1);
  o.wait_readers_s = p.number("wait-readers", 0);
  o.linger_s = p.number("linger", 2);
  const auto st = sm::ground::replay(o, g_stop);
  std::printf("sm-ground: replayed %llu messages onto domain %d (%llu skipped, %llu malformed)%s%s\n",
              static_cast<unsigned long long>(st.published), o.domain, static_cast<unsigned long long>(st.skipped),
              static_cast<unsigned long long>(st.malformed),
              st.truncated ? "; the file ends without a footer (read to its last chunk)" : "",
              st.readers_matched ? "" : "; not every topic had a reader when it started");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Frames are MiB each: keep freed blocks for reuse instead of returning them to the kernel after
  // every sample (page faults cost more than the copies in this VM; toolchain-notes.md).
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, 64 << 20);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);
  const std::string usage = "usage: sm-ground console|record|replay [options]   (sm-ground <command> --help for each)\n";
  if (argc < 2) {
    std::fprintf(stderr, "%s", usage.c_str());
    return 64;
  }
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "help") return std::fputs(usage.c_str(), stdout), 0;
  try {
    if (cmd == "console") return console_main(argc - 1, argv + 1);
    if (cmd == "record") return record_main(argc - 1, argv + 1);
    if (cmd == "replay") return replay_main(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sm-ground %s: %s\n", cmd.c_str(), e.what());
    return 1;
  }
  std::fprintf(stderr, "sm-ground: unknown command '%s'\n%s", cmd.c_str(), usage.c_str());
  return 64;
}
