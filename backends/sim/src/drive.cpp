// sm-sim-drive: drive a simulator (or any backend of the Redis contract) by hand and look at what the
// camera sees. Actions run in order; after each one that captures, the frame is saved as PNG.
//   sm-sim-drive --redis-port P [--redis-host H] [--out DIR] ACTION...
//     move DX DY DZ            body-frame translation, m
//     turn DPITCH DROLL DYAW   body-frame rotation, degrees (sent as radians)
//     expose EV                exposure compensation (a backend may capture only at the next motion)
//     snapshot                 zero pose change: "capture now"
//   e.g. sm-sim-drive --redis-port 6379 --out /tmp/look snapshot move 4 0 0 turn 0 0 10 snapshot
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <algorithm>

#include "spacemind/cli.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"

namespace ct = sm::contract;

namespace {
int usage(FILE* to = stderr) {
  std::fprintf(to,
               "usage: sm-sim-drive --redis-port P [--redis-host H] [--out DIR] "
               "{move DX DY DZ | turn DPITCH DROLL DYAW | expose EV | snapshot}...\n");
  return to == stderr ? 64 : 0;
}
std::string now_ns() {
  return std::to_string(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}
bool number(const char* s, double* out) {
  char* end = nullptr;
  *out = std::strtod(s, &end);
  return end && *end == '\0' && std::isfinite(*out);
}
bool save(const std::string& dir, const std::string& file, const std::string& message_json) {
  std::string err;
  auto m = ct::parse_image_message(message_json, &err);
  if (!m) {
    std::fprintf(stderr, "%s: not saved: %s\n", file.c_str(), err.c_str());
    return false;
  }
  std::ofstream(dir + "/" + file, std::ios::binary)
      .write(reinterpret_cast<const char*>(m->png.data()), static_cast<std::streamsize>(m->png.size()));
  return true;
}
}  // namespace

int main(int argc, char** argv) {
  sm::redis::Options o;
  std::string out = ".";
  // options first, then the commands (whose numbers may be negative: never taken for options)
  int i = 1;
  while (i < argc && std::string(argv[i]).rfind("--", 0) == 0) i += std::string(argv[i]).find('=') == std::string::npos ? 2 : 1;
  i = std::min(i, argc);
  static const std::vector<sm::cli::Option> options = {sm::cli::Option::Int("redis-port", "P", "Redis port", 1, 65535),
                                                       {"redis-host", "H", "Redis host [127.0.0.1]"},
                                                       {"out", "DIR", "where snapshots go [.]"}};
  const auto parsed = sm::cli::parse(i, argv, 1, options);
  if (!parsed.error.empty()) {
    std::fprintf(stderr, "sm-sim-drive: %s\n", parsed.error.c_str());
    return usage();
  }
  if (parsed.help) return usage(stdout);
  if (parsed.has("redis-port")) o.port = static_cast<int>(parsed.integer("redis-port"));
  o.host = parsed.get("redis-host", o.host);
  out = parsed.get("out", out);
  if (i >= argc) return usage();
  std::filesystem::create_directories(out);
  sm::redis::Client cmd, sub;
  std::string err;
  if (!cmd.connect(o, &err) || !sub.connect(o, &err) || !sub.subscribe({ct::kImageChannel}, &err)) {
    std::fprintf(stderr, "cannot reach Redis at %s:%d: %s\n", o.host.c_str(), o.port, err.c_str());
    return 1;
  }
  int shot = 0;
  while (i < argc) {
    std::string a = argv[i++];
    std::string channel, payload;
    double v[3] = {0, 0, 0};
    int n = a == "move" || a == "turn" ? 3 : a == "expose" ? 1 : a == "snapshot" ? 0 : -1;
    if (n < 0 || i + n > argc) return usage();
    for (int k = 0; k < n; ++k)
      if (!number(argv[i + k], &v[k])) {
        std::fprintf(stderr, "%s: '%s' is not a number\n", a.c_str(), argv[i + k]);
        return 64;
      }
    i += n;
    const std::string ts = now_ns();
    if (a == "expose") {
      channel = ct::kExposureChannel, payload = ct::exposure_message(v[0], ts);
    } else {
      ct::PoseChange c;
      if (a == "move") c.dx = v[0], c.dy = v[1], c.dz = v[2];
      if (a == "turn") c.dpitch = v[0] * M_PI / 180, c.droll = v[1] * M_PI / 180, c.dyaw = v[2] * M_PI / 180;
      c.timestamp = ts;
      channel = ct::kPoseChangeChannel, payload = ct::pose_change_message(c);
    }
    if (!cmd.command({"PUBLISH", channel, payload}, &err)) {
      std::fprintf(stderr, "publish failed: %s\n", err.c_str());
      return 1;
    }
    if (a == "expose") {
      std::printf("exposure %.2f EV sent (applies from the next capture)\n", v[0]);
      continue;
    }
    // Wait for a frame newer than the command.
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    std::string frame;
    while (frame.empty() && std::chrono::steady_clock::now() < deadline) {
      std::vector<sm::redis::Message> msgs;
      if (!sub.read_messages(&msgs, 200, &err)) break;
      for (auto& m : msgs) {
        auto img = ct::parse_image_message(m.payload, &err);
        if (img && img->stamp_ns > std::stoull(ts)) frame = m.payload;
      }
    }
    if (frame.empty()) {
      std::fprintf(stderr, "%s: no new frame within 10 s\n", a.c_str());
      return 1;
    }
    ++shot;
    const std::string base = "frame_" + std::to_string(shot);
    save(out, base + "_rgb.png", frame);
    auto seg = cmd.command({"GET", ct::kSegmentationKey}, &err);
    if (seg && seg->type == sm::redis::Reply::Type::String) save(out, base + "_seg.png", seg->str);
    auto truth = cmd.command({"GET", ct::kPoseTruthKey}, &err);
    std::string where;
    if (truth && truth->type == sm::redis::Reply::Type::String) {
      if (auto t = ct::parse_pose_truth(truth->str, &err)) {
        char b[96];
        std::snprintf(b, sizeof b, " (truth: distance %.3f m, azimuth %.1f deg)", t->range(), t->azimuth_deg.value_or(0));
        where = b;
      }
    }
    std::printf("%s -> %s/%s_rgb.png%s\n", a.c_str(), out.c_str(), base.c_str(), where.c_str());
  }
  return 0;
}
