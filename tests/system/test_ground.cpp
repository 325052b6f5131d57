// The ground segment (sm-ground, Cyclone DDS) against flight-side publishers (Fast DDS) and whole
// episodes: the MCAP recorder checked by the official MCAP readers (complete and killed with -9),
// the console's commanding (token, origin, acks), replay driving a console to the recorded steps,
// and the console in a real headless Chromium during a live episode that it aborts.
#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "spacemind/campaign/campaign.hpp"
#include "spacemind/campaign/results.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/mcap/mcap.hpp"
#include "support/bus_test.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string ground_exe() { return sm::test::binary_dir() + "/bin/sm-ground"; }
std::string js_dir(const std::string& d) { return sm::test::source_dir() + "/tests/" + d; }
bool npm_installed(const std::string& d, const std::string& package) {
  return fs::exists(js_dir(d) + "/node_modules/" + package + "/package.json");
}

std::string fresh_dir(const std::string& name) {
  std::string t = "/tmp/sm-ground-" + name + "-XXXXXX";
  char* d = ::mkdtemp(t.data());
  return d ? std::string(d) : std::string();
}

// Messages in a (possibly still growing) recording, by topic, read with our reader.
std::map<std::string, int> count_messages(const std::string& file) {
  std::map<std::string, int> n;
  try {
    sm::mcap::Reader r(file);
    sm::mcap::Message m;
    while (r.next(m)) ++n[r.channels().at(m.channel_id).topic];
  } catch (const std::exception&) {}
  return n;
}

std::string only_mcap(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".mcap") files.push_back(e.path().string());
  return files.size() == 1 ? files[0] : std::string();
}

bool wait_for(const std::function<bool()>& cond, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (cond()) return true;
    std::this_thread::sleep_for(50ms);  // polling a file or an HTTP state, bounded
  }
  return cond();
}

// Runs the official-reader checker; one JSON object per line.
std::vector<json> official_read(const std::string& file, bool truncated, int* rc) {
  std::vector<std::string> argv = {"/usr/bin/env", "node", js_dir("ground_js") + "/mcap_check.mjs", file};
  if (truncated) argv.push_back("--truncated");
  sm::test::Subprocess p(argv);
  *rc = p.wait_exit(60s);
  std::vector<json> lines;
  std::istringstream in(p.output());
  for (std::string line; std::getline(in, line);) {
    json j = json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.is_object()) lines.push_back(j);
  }
  if (*rc != 0) ADD_FAILURE() << p.output().substr(0, 2000);
  return lines;
}

class GroundRecorderTest : public sm::test::BusTest {};

// 64-bit integers come from the JavaScript reader as strings (BigInt).
std::uint64_t u64(const json& j) { return j.is_string() ? std::stoull(j.get<std::string>()) : j.get<std::uint64_t>(); }

// The source in the SampleHeader that starts each of our CDR messages (stamp_ns, source, seq).
std::string source_of(const std::string& cdr) {
  if (cdr.size() < 16) return {};
  std::uint32_t len = 0;
  std::memcpy(&len, cdr.data() + 12, 4);
  if (len == 0 || 16 + len > cdr.size()) return {};
  return cdr.substr(16, len - 1);
}

// Messages in a (possibly still growing) recording, by topic, probes left out.
std::map<std::string, int> count_published(const std::string& file) {
  std::map<std::string, int> n;
  try {
    sm::mcap::Reader r(file);
    sm::mcap::Message m;
    while (r.next(m))
      if (source_of(m.data) != "probe") ++n[r.channels().at(m.channel_id).topic];
  } catch (const std::exception&) {}
  return n;
}

// A writer matched on our side may not yet be matched on the recorder's, and a volatile reader
// never gets what was written before its match: so each writer first sends probes (source
// "probe", left out of every count) until the recording holds one.
template <class T, class W>
bool prime(W& writer, const std::string& topic, const std::string& file) {
  return wait_for(
      [&] {
        T probe;
        probe.header().source("probe");
        writer.write(probe);
        return count_messages(file)[topic] > 0;
      },
      20s);
}

// Console URL and token from "sm-ground: console on domain N ...: http://127.0.0.1:P/#token=T".
struct ConsoleUrl {
  std::string host;
  int port = 0;
  std::string token;
};
std::optional<ConsoleUrl> parse_url(const std::string& out) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex(R"(http://([0-9.]+):(\d+)/#token=([0-9a-zA-Z]+))"))) return std::nullopt;
  return ConsoleUrl{m[1], std::stoi(m[2]), m[3]};
}

json get_json(httplib::Client& c, const std::string& path) {
  auto r = c.Get(path.c_str());
  if (!r || r->status != 200) return nullptr;
  return json::parse(r->body, nullptr, false);
}

}  // namespace

// Every sample the flight side publishes (Fast DDS) is in the recording, and the official readers
// (@mcap/core, CRCs checked, indexed and streamed) decode it with the embedded IDL schema into the
// fields that were published; camera frames also come as ROS 2 images.
TEST_F(GroundRecorderTest, EveryPublishedSampleIsInTheRecordingAndTheOfficialReaderDecodesItsFields) {
  if (!npm_installed("ground_js", "@mcap/core"))
    GTEST_SKIP() << "npm packages missing: run `npm ci` in tests/ground_js (scripts/test.sh does)";
  const std::string dir = fresh_dir("rec");
  sm::bus::Writer<sm::Heartbeat> hb(*world_, sm::topics::kHeartbeat, sm::bus::QosPreset::Telemetry, "agent");
  sm::bus::Writer<sm::StepRecord> steps(*world_, sm::topics::kStepRecord, sm::bus::QosPreset::Record, "agent");
  sm::bus::Writer<sm::Image> images(*world_, sm::topics::kImage, sm::bus::QosPreset::BulkImage, "gateway_redis");
  sm::test::Subprocess rec({ground_exe(), "record", dir, "--domain", std::to_string(domain_)});
  ASSERT_TRUE(rec.wait_for_output("recording domain", 20s)) << rec.output();
  ASSERT_TRUE(hb.wait_for_match(1, 20s) && steps.wait_for_match(1, 20s) && images.wait_for_match(1, 20s)) << "the recorder's readers";
  const std::string file = only_mcap(dir);
  ASSERT_FALSE(file.empty()) << "one file in " << dir;
  ASSERT_TRUE(prime<sm::Heartbeat>(hb, sm::topics::kHeartbeat, file) && prime<sm::StepRecord>(steps, sm::topics::kStepRecord, file) &&
              prime<sm::Image>(images, sm::topics::kImage, file));

  for (unsigned i = 1; i <= 20; ++i) {
    sm::Heartbeat h;
    h.component_type("agent.Agent");
    h.pid(4242);
    h.uptime_s(i * 0.5);
    sm::NamedCounter c;
    c.name("steps");
    c.value(i * 10);
    h.counters().push_back(c);
    ASSERT_TRUE(hb.write(h));
  }
  for (unsigned i = 1; i <= 5; ++i) {
    sm::StepRecord r;
    r.episode_id("ep-rec");
    r.step(i);
    r.tool("move_forward");
    r.arguments_json(json{{"distance_m", i}}.dump());
    r.range_m(20.0 - i);
    ASSERT_TRUE(steps.write(r));
  }
  for (unsigned i = 1; i <= 3; ++i) {
    sm::Image img;
    img.width(8);
    img.height(4);
    img.encoding("rgb8");
    img.step(24);
    img.data(std::vector<uint8_t>(96, static_cast<uint8_t>(i)));
    ASSERT_TRUE(images.write(img));
  }
  ASSERT_TRUE(wait_for(
      [&] {
        auto n = count_published(file);
        return n["sm/hk/heartbeat"] == 20 && n["sm/agent/step"] == 5 && n["sm/sensor/image"] == 3;
      },
      20s))
      << "the recorder flushes a chunk at least once a second; found " << json(count_published(file)).dump();
  rec.signal(SIGINT);
  ASSERT_EQ(rec.wait_exit(20s), 0) << rec.output();
  EXPECT_NE(rec.output().find(", 0 lost by the readers"), std::string::npos) << rec.output();

  int rc = 0;
  const auto lines = official_read(file, false, &rc);
  ASSERT_EQ(rc, 0);
  std::vector<json> heartbeats, step_msgs, image_msgs, ros_images;
  for (const json& l : lines) {
    if (!l.contains("topic") || (l["decoded"].contains("header") && l["decoded"]["header"].value("source", "") == "probe")) continue;
    if (l["topic"] == "sm/hk/heartbeat") heartbeats.push_back(l);
    if (l["topic"] == "sm/agent/step") step_msgs.push_back(l);
    if (l["topic"] == "sm/sensor/image") image_msgs.push_back(l);
    if (l["topic"] == "/camera/image") ros_images.push_back(l);
  }
  ASSERT_EQ(heartbeats.size(), 20u);
  for (unsigned i = 0; i < 20; ++i) {
    const json& d = heartbeats[i]["decoded"];
    EXPECT_EQ(heartbeats[i]["schema"], "sm::Heartbeat");
    EXPECT_EQ(d["header"]["source"], "agent");
    EXPECT_EQ(u64(d["header"]["seq"]), u64(heartbeats[0]["decoded"]["header"]["seq"]) + i) << "every sample, in order";
    EXPECT_EQ(d["component_type"], "agent.Agent");
    EXPECT_EQ(d["pid"], 4242);
    EXPECT_DOUBLE_EQ(d["uptime_s"].get<double>(), (i + 1) * 0.5);
    ASSERT_EQ(d["counters"].size(), 1u);
    EXPECT_EQ(d["counters"][0]["name"], "steps");
    EXPECT_EQ(u64(d["counters"][0]["value"]), (i + 1) * 10);
    EXPECT_LE(std::stoull(heartbeats[i]["publish_time"].get<std::string>()),
              std::stoull(heartbeats[i]["log_time"].get<std::string>()) + 1000000000ull)
        << "publish time is the source stamp, log time the receive stamp";
  }
  ASSERT_EQ(step_msgs.size(), 5u);
  for (unsigned i = 0; i < 5; ++i) {
    const json& d = step_msgs[i]["decoded"];
    EXPECT_EQ(d["episode_id"], "ep-rec");
    EXPECT_EQ(d["step"], i + 1);
    EXPECT_EQ(d["tool"], "move_forward");
    EXPECT_EQ(json::parse(d["arguments_json"].get<std::string>())["distance_m"], i + 1);
    EXPECT_DOUBLE_EQ(d["range_m"].get<double>(), 20.0 - (i + 1));
  }
  ASSERT_EQ(image_msgs.size(), 3u);
  EXPECT_EQ(image_msgs[0]["decoded"]["width"], 8);
  EXPECT_EQ(image_msgs[0]["decoded"]["encoding"], "rgb8");
  EXPECT_EQ(image_msgs[0]["decoded"]["data"]["bytes"], 96);
  ASSERT_EQ(ros_images.size(), 3u) << "camera frames also in a schema Foxglove shows";
  EXPECT_EQ(ros_images[0]["schema"], "sensor_msgs/msg/Image");
  EXPECT_EQ(ros_images[0]["decoded"]["width"], 8);
  EXPECT_EQ(ros_images[0]["decoded"]["encoding"], "rgb8");
  const json& summary = lines.back()["summary"];
  EXPECT_EQ(summary["crc_checked"], true);
  EXPECT_EQ(summary["indexed"], true);
  fs::remove_all(dir);
}

// With --split-episode each episode gets a file of its own, named for it, holding its samples.
TEST_F(GroundRecorderTest, SplitPerEpisodeGivesEachEpisodeAFileNamedForIt) {
  const std::string dir = fresh_dir("split");
  sm::bus::Writer<sm::EpisodeStatus> status(*world_, sm::topics::kEpisodeStatus, sm::bus::QosPreset::State, "agent");
  sm::bus::Writer<sm::StepRecord> steps(*world_, sm::topics::kStepRecord, sm::bus::QosPreset::Record, "agent");
  sm::test::Subprocess rec({ground_exe(), "record", dir, "--domain", std::to_string(domain_), "--split-episode"});
  ASSERT_TRUE(rec.wait_for_output("recording domain", 20s)) << rec.output();
  auto file_of = [&](const std::string& id) {
    std::string safe = id;
    for (char& ch : safe) ch = ch == '/' ? '_' : ch;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().filename().string().find(safe + ".mcap") != std::string::npos) return e.path().string();
    return std::string();
  };
  auto episode = [&](const std::string& id, unsigned n) {
    sm::EpisodeStatus st;
    st.episode_id(id);
    st.state(sm::EPISODE_RUNNING);
    ASSERT_TRUE(status.write(st));
    ASSERT_TRUE(wait_for([&] { return !file_of(id).empty(); }, 20s)) << "a file for " << id;  // transient local: arrives once matched
    for (unsigned i = 1; i <= n; ++i) {
      sm::StepRecord r;
      r.episode_id(id);
      r.step(i);
      ASSERT_TRUE(steps.write(r));
    }
    ASSERT_TRUE(wait_for([&] { return count_published(file_of(id))["sm/agent/step"] == static_cast<int>(n); }, 20s));
  };
  episode("ep-a", 3);
  episode("ep-b/../x", 2);  // not a path: the name is made safe
  rec.signal(SIGINT);
  ASSERT_EQ(rec.wait_exit(20s), 0) << rec.output();
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 2u) << "the empty file before the first episode is not kept";
  EXPECT_EQ(files[0], "spacemind-1-ep-a.mcap");
  EXPECT_EQ(files[1], "spacemind-2-ep-b_.._x.mcap");
  EXPECT_EQ(count_published(dir + "/" + files[0])["sm/agent/step"], 3);
  EXPECT_EQ(count_published(dir + "/" + files[1])["sm/agent/step"], 2);
  sm::mcap::Reader closed(dir + "/" + files[0]);
  sm::mcap::Message m;
  while (closed.next(m)) {}
  EXPECT_FALSE(closed.truncated()) << "a rotated file is closed with its summary and footer";
  fs::remove_all(dir);
}

// A recorder killed with -9 leaves a file the official stream reader reads, CRCs checked, up to
// its last chunk: everything that had been flushed is there, decoded as published.
TEST_F(GroundRecorderTest, ARecorderKilledWithSignal9LeavesAFileReadableToItsLastChunk) {
  if (!npm_installed("ground_js", "@mcap/core"))
    GTEST_SKIP() << "npm packages missing: run `npm ci` in tests/ground_js (scripts/test.sh does)";
  const std::string dir = fresh_dir("kill");
  sm::bus::Writer<sm::TelemetryPoint> tp(*world_, sm::topics::kTelemetry, sm::bus::QosPreset::Telemetry, "control");
  sm::test::Subprocess rec({ground_exe(), "record", dir, "--domain", std::to_string(domain_), "--compression", "lz4"});
  ASSERT_TRUE(rec.wait_for_output("recording domain", 20s)) << rec.output();
  ASSERT_TRUE(tp.wait_for_match(1, 20s));
  const std::string file = only_mcap(dir);
  ASSERT_FALSE(file.empty());
  ASSERT_TRUE(prime<sm::TelemetryPoint>(tp, sm::topics::kTelemetry, file));
  for (int i = 1; i <= 30; ++i) {
    sm::TelemetryPoint p;
    p.name("control.delta_v_used");
    p.value(i * 0.25);
    p.unit("m");
    ASSERT_TRUE(tp.write(p));
  }
  ASSERT_TRUE(wait_for([&] { return count_published(file)["sm/hk/telemetry"] == 30; }, 20s))
      << "flushed within a second; found " << count_published(file)["sm/hk/telemetry"];
  rec.signal(SIGKILL);
  rec.wait_exit(10s);
  {
    sm::mcap::Reader ours(file);
    sm::mcap::Message m;
    int n = 0;
    while (ours.next(m)) n += source_of(m.data) != "probe";
    EXPECT_TRUE(ours.truncated()) << "no footer: the recorder never closed the file";
    EXPECT_EQ(n, 30);
  }
  int rc = 0;
  const auto lines = official_read(file, true, &rc);
  ASSERT_EQ(rc, 0);
  std::vector<double> values;
  for (const json& l : lines)
    if (l.value("topic", "") == "sm/hk/telemetry" && l["decoded"]["header"]["source"] != "probe")
      values.push_back(l["decoded"]["value"].get<double>());
  ASSERT_EQ(values.size(), 30u);
  for (int i = 0; i < 30; ++i) EXPECT_DOUBLE_EQ(values[i], (i + 1) * 0.25);
  EXPECT_EQ(lines.back()["summary"]["crc_checked"], true);
  fs::remove_all(dir);
}

// Reading the console needs nothing; a command needs the token, from this origin; a command sent
// is acknowledged by every component it reached, and the ack is shown with its origin.
TEST(GroundConsole, CommandsNeedTheTokenAndThisOriginAndShowTheirAcks) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  sm::test::Subprocess demo(
      {sm::test::spacemind_exe(), "launch", sm::test::source_dir() + "/deployment/demo.xml", "--domain", std::to_string(domain)});
  sm::test::Subprocess console({ground_exe(), "console", "--domain", std::to_string(domain), "--port", "0"});
  ASSERT_TRUE(console.wait_for_output("#token=", 20s)) << console.output();
  const auto url = parse_url(console.output());
  ASSERT_TRUE(url) << console.output();
  EXPECT_EQ(url->host, "127.0.0.1") << "binds loopback by default";
  httplib::Client c(url->host, url->port);
  c.set_read_timeout(10, 0);
  ASSERT_TRUE(wait_for(
      [&] {
        json s = get_json(c, "/api/state");
        if (!s.is_object()) return false;
        std::set<std::string> names;
        for (const json& comp : s["components"]) names.insert(comp["name"].get<std::string>());
        return names.count("camera") && names.count("frame_counter") && names.count("health") && !s["frame"].is_null();
      },
      30s))
      << "heartbeats of the demo's three components and a camera frame";
  auto frame = c.Get("/api/frame");
  ASSERT_TRUE(frame && frame->status == 200);
  EXPECT_EQ(frame->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(frame->body.substr(1, 3), "PNG");

  const std::string body = json{{"target", "*"}, {"name", "noop"}, {"args", json::object()}}.dump();
  auto none = c.Post("/api/command", body, "application/json");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401) << "no token";
  auto wrong = c.Post("/api/command", httplib::Headers{{"Authorization", "Bearer not-the-token"}}, body, "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401) << "a wrong token";
  auto cross = c.Post("/api/command", httplib::Headers{{"Authorization", "Bearer " + url->token}, {"Origin", "http://evil.example"}}, body,
                      "application/json");
  ASSERT_TRUE(cross);
  EXPECT_EQ(cross->status, 403) << "another origin, even with the token";
  auto ok = c.Post("/api/command", httplib::Headers{{"Authorization", "Bearer " + url->token}}, body, "application/json");
  ASSERT_TRUE(ok);
  ASSERT_EQ(ok->status, 202) << ok->body;
  const auto id = json::parse(ok->body)["correlation_id"].get<std::uint64_t>();
  json cmd;
  ASSERT_TRUE(wait_for(
      [&] {
        cmd = get_json(c, "/api/command/" + std::to_string(id));
        return cmd.is_object() && cmd["acks"].size() >= 3;
      },
      15s))
      << cmd.dump();
  EXPECT_EQ(cmd["status"], "accepted");
  EXPECT_EQ(cmd["origin"], "console 127.0.0.1");
  // a command nobody answers shows as timed out, not as pending forever
  auto lost = c.Post("/api/command", httplib::Headers{{"Authorization", "Bearer " + url->token}},
                     json{{"target", "nobody"}, {"name", "noop"}}.dump(), "application/json");
  ASSERT_TRUE(lost && lost->status == 202);
  const auto lost_id = json::parse(lost->body)["correlation_id"].get<std::uint64_t>();
  json timed_out;
  ASSERT_TRUE(wait_for(
      [&] {
        timed_out = get_json(c, "/api/command/" + std::to_string(lost_id));
        return timed_out.is_object() && timed_out["status"] != "pending";
      },
      15s));
  EXPECT_EQ(timed_out["status"], "timeout") << timed_out.dump();
  // the components' telemetry points are shown with them
  json state = get_json(c, "/api/state");
  bool telemetry = false;
  for (const json& comp : state["components"]) telemetry |= !comp["telemetry"].empty();
  EXPECT_TRUE(telemetry) << "no component shows a telemetry point";
  auto bad =
      c.Post("/api/command", httplib::Headers{{"Authorization", "Bearer " + url->token}}, "{\"target\": \"agent\"}", "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400) << "no command name: a clear error";
  console.signal(SIGINT);
  EXPECT_EQ(console.wait_exit(20s), 0);
  demo.signal(SIGINT);
  demo.wait_exit(30s);
}

// The campaign page reads the campaign's database: progress, success rate, groups, recent episodes.
TEST(GroundConsole, TheCampaignPageReadsTheCampaignDatabase) {
  const std::string dir = fresh_dir("campaign");
  {
    const std::string f = sm::test::write_temp_file("two.yaml", "name: two\nmatrix: {satellite: [CAPSTONE, IBEX]}\nrepetitions: 2\n");
    std::string err;
    auto c = sm::campaign::load(f, sm::campaign::Known::shipped(), &err);
    ASSERT_TRUE(c) << err;
    sm::campaign::ResultsDb db(dir + "/results.sqlite");
    ASSERT_EQ(db.register_campaign(*c, {{"model", "standin"}}), "");
    for (int i = 0; i < 3; ++i) {
      auto r = db.claim_next(dir, 100);
      ASSERT_TRUE(r);
      db.finish(r->key, {{"success", i != 1}, {"steps", 4 + i}, {"failure", i == 1 ? "timeout" : ""}}, json::object(), json::object());
    }
  }
  sm::test::use_loopback_transport();
  sm::test::Subprocess console(
      {ground_exe(), "console", "--domain", std::to_string(sm::test::unique_domain()), "--port", "0", "--campaign", dir});
  ASSERT_TRUE(console.wait_for_output("#token=", 20s)) << console.output();
  const auto url = parse_url(console.output());
  ASSERT_TRUE(url);
  httplib::Client c(url->host, url->port);
  const json j = get_json(c, "/api/campaign");
  ASSERT_TRUE(j.is_object()) << console.output();
  EXPECT_EQ(j["available"], true);
  EXPECT_EQ(j["name"], "two");
  EXPECT_EQ(j["total"], 4);
  EXPECT_EQ(j["done"], 3);
  EXPECT_EQ(j["succeeded"], 2);
  EXPECT_NEAR(j["success_rate"].get<double>(), 2.0 / 3.0, 1e-9);
  ASSERT_FALSE(j["groups"].empty());
  int in_groups = 0;
  for (const json& g : j["groups"]) in_groups += g["episodes"].get<int>();
  EXPECT_EQ(in_groups, 4) << j["groups"].dump();
  ASSERT_EQ(j["recent"].size(), 3u);
  EXPECT_EQ(get_json(c, "/api/state")["ground"]["campaign"], true);
  console.signal(SIGINT);
  EXPECT_EQ(console.wait_exit(20s), 0);
  fs::remove_all(dir);
}

// The main job with --console: the page in a real headless Chromium shows live heartbeats, a camera
// frame and the steps as they happen; without the token it cannot command; the abort it sends ends
// the episode as aborted and the page shows the ack.
TEST(GroundConsole, ABrowserSeesTheLiveEpisodeAndItsAbortEndsItAsAborted) {
  if (!npm_installed("ground_browser", "playwright-core"))
    GTEST_SKIP() << "npm packages missing: run `npm ci` in tests/ground_browser (scripts/test.sh does)";
  if (!fs::exists("/usr/bin/chromium")) GTEST_SKIP() << "Debian chromium missing (scripts/install-deps.sh installs it)";
  const std::string out = fresh_dir("browser") + "/episode";
  sm::test::Subprocess run({sm::test::spacemind_exe(), "run", "--console", "--out", out, "--max-steps", "200", "--set",
                            "standin_latency=1.5", "--task", "fly-around-above"});
  ASSERT_TRUE(run.wait_for_output("#token=", 60s)) << run.output();
  const auto url = parse_url(run.output());
  ASSERT_TRUE(url);
  sm::test::Subprocess check({"/usr/bin/env", "node", js_dir("ground_browser") + "/console_check.mjs", "--url",
                              "http://" + url->host + ":" + std::to_string(url->port), "--token", url->token, "--chromium",
                              "/usr/bin/chromium", "--timeout-s", "90", "--scenario", "abort"});
  const int rc = check.wait_exit(150s);
  EXPECT_EQ(rc, 0) << check.output();
  ASSERT_EQ(run.wait_exit(120s), 1 + 2) << run.output();  // a failed episode (aborted) exits 3
  EXPECT_NE(run.output().find("OUTCOME: FAILURE - aborted"), std::string::npos) << run.output();
  std::ifstream in(out + "/summary.json");
  const json summary = json::parse(in, nullptr, false);
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary.value("failure", ""), "aborted") << summary.dump();
  fs::remove_all(fs::path(out).parent_path());
}

// A recorded episode replayed onto another domain drives a console there to the same final step
// list as the episode's own steps.jsonl, and the same verdict.
TEST(GroundReplay, AReplayedEpisodeGivesAConsoleTheSameFinalStepsAndVerdict) {
  sm::test::use_loopback_transport();
  const std::string out = fresh_dir("replay") + "/episode";
  sm::test::Subprocess run({sm::test::spacemind_exe(), "run", "--console", "--out", out});
  const int rc = run.wait_exit(180s);
  ASSERT_TRUE(rc == 0 || rc == 3) << run.output();
  std::vector<json> expected;
  std::ifstream in(out + "/steps.jsonl");
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) expected.push_back(json::parse(line));
  ASSERT_FALSE(expected.empty()) << "no steps.jsonl from the episode:\n" << run.output();
  const std::string file = only_mcap(out + "/recording");
  ASSERT_FALSE(file.empty()) << "the episode's recording";
  {
    // the episode starts only once the console sees the deployment: its recording has it all
    auto n = count_messages(file);
    EXPECT_GE(n["sm/sensor/image"], static_cast<int>(expected.size())) << "a frame for every step";
    EXPECT_GE(n["sm/referee/pose_truth"], 1);
    EXPECT_GE(n["sm/agent/episode"], 2) << "the episode's start and end";
    EXPECT_EQ(n["sm/agent/step"], static_cast<int>(expected.size()));
  }

  const int domain = sm::test::unique_domain();
  sm::test::Subprocess console({ground_exe(), "console", "--domain", std::to_string(domain), "--port", "0"});
  ASSERT_TRUE(console.wait_for_output("#token=", 20s)) << console.output();
  const auto url = parse_url(console.output());
  ASSERT_TRUE(url);
  sm::test::Subprocess replay({ground_exe(), "replay", file, "--domain", std::to_string(domain), "--rate", "2", "--wait-readers", "20"});
  ASSERT_EQ(replay.wait_exit(120s), 0) << replay.output();
  EXPECT_EQ(replay.output().find("not every topic had a reader"), std::string::npos) << replay.output();
  httplib::Client c(url->host, url->port);
  json state;
  ASSERT_TRUE(wait_for(
      [&] {
        state = get_json(c, "/api/state");
        return state.is_object() && state["episode"].is_object() && state["episode"]["steps"].size() == expected.size() &&
               state["episode"]["verdict"].is_object();
      },
      30s))
      << state.dump().substr(0, 2000);
  const json& steps = state["episode"]["steps"];
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(steps[i]["step"], expected[i]["step"]);
    EXPECT_EQ(steps[i]["tool"], expected[i]["tool"]) << "step " << i + 1;
    EXPECT_EQ(steps[i]["arguments"], expected[i]["arguments"]) << "step " << i + 1;
  }
  std::ifstream sin(out + "/summary.json");
  const json summary = json::parse(sin, nullptr, false);
  EXPECT_EQ(state["episode"]["verdict"]["success"], summary.value("success", false));
  // the referee's truth was recorded and replayed, but is shown only when asked for, labelled
  EXPECT_FALSE(state.contains("truth")) << "truth in the default state";
  const json with_truth = get_json(c, "/api/state?truth=1");
  ASSERT_TRUE(with_truth["truth"].is_object()) << "the recording's pose truth reached the console";
  EXPECT_NE(with_truth["truth"]["label"].get<std::string>().find("TRUTH"), std::string::npos);
  console.signal(SIGINT);
  console.wait_exit(20s);
  fs::remove_all(fs::path(out).parent_path());
}

// The operator in the loop from the console: a motion control holds for approval shows as pending,
// the console's approve_motion sends it (signed by the console), and the console's e-stop shows as
// engaged; control is a real component in a launched deployment.
TEST(GroundConsole, AMotionWaitingForApprovalIsShownAndTheConsoleApprovesItAndStopsTheRobot) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  const std::string xml = sm::test::write_temp_file("operator.xml", R"(<deployment name="operator" domain="1">
  <process name="flight">
    <component name="control" type="control.Control">
      <param name="approval" value="each"/>
      <param name="observation_timeout_s" value="1"/>
    </component>
  </process>
</deployment>
)");
  sm::test::Subprocess flight({sm::test::spacemind_exe(), "launch", xml, "--domain", std::to_string(domain)});
  sm::test::Subprocess console({ground_exe(), "console", "--domain", std::to_string(domain), "--port", "0"});
  ASSERT_TRUE(console.wait_for_output("#token=", 20s)) << console.output();
  const auto url = parse_url(console.output());
  ASSERT_TRUE(url) << console.output();
  httplib::Client c(url->host, url->port);
  c.set_read_timeout(10, 0);
  sm::bus::Participant p({domain, "operator-test", ""});
  // commands as a backend tells them apart: control may send an unobserved command once more (the
  // same command id and stamp), which is still one motion
  std::mutex sent_mu;
  std::set<std::uint64_t> sent_ids;
  sm::bus::Reader<sm::PoseChange> backend(p, sm::topics::kPoseChange, sm::bus::QosPreset::Command, [&](const sm::PoseChange& m) {
    std::lock_guard<std::mutex> lk(sent_mu);
    sent_ids.insert(m.command_id());
  });
  auto sent = [&] {
    std::lock_guard<std::mutex> lk(sent_mu);
    return sent_ids.size();
  };
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> tools(p, sm::topics::tool_backend_service("control"));
  ASSERT_TRUE(tools.wait_for_service(30s)) << flight.output();
  json reply;
  std::thread call([&] {
    sm::ToolRequest r;
    r.tool("set_attitude");
    r.mcp_json(
        json{{"method", "tools/call"}, {"params", {{"name", "set_attitude"}, {"arguments", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 10}}}}}}
            .dump());
    auto rep = tools.call(r, 40s);
    if (rep) reply = json::parse(rep->mcp_json());
  });
  json pending;
  EXPECT_TRUE(wait_for(
      [&] {
        json s = get_json(c, "/api/state");
        if (!s.is_object() || s["operator"]["pending"].empty()) return false;
        pending = s["operator"]["pending"][0];
        return true;
      },
      20s))
      << "the console never showed the motion waiting";
  EXPECT_EQ(pending.value("summary", ""), "dyaw +10.0 deg") << pending.dump();
  EXPECT_EQ(sent(), 0u) << "nothing reaches the backend before the approval";
  const httplib::Headers auth{{"Authorization", "Bearer " + url->token}};
  auto ok = c.Post("/api/command", auth,
                   json{{"target", "control"}, {"name", "approve_motion"}, {"args", {{"command_id", pending["command_id"]}}}}.dump(),
                   "application/json");
  ASSERT_TRUE(ok && ok->status == 202) << (ok ? ok->body : "no answer");
  call.join();
  ASSERT_TRUE(reply.is_object()) << "no tool reply";
  EXPECT_NE(reply.dump().find("approved by sm-ground console"), std::string::npos) << reply.dump();
  EXPECT_EQ(sent(), 1u) << "the approved motion went to the backend";
  EXPECT_TRUE(wait_for([&] { return get_json(c, "/api/state")["operator"]["pending"].empty(); }, 10s)) << "decided: no longer pending";
  auto stop = c.Post("/api/command", auth, json{{"target", "control"}, {"name", "estop"}, {"args", {{"reason", "console test"}}}}.dump(),
                     "application/json");
  ASSERT_TRUE(stop && stop->status == 202);
  json estop;
  EXPECT_TRUE(wait_for(
      [&] {
        estop = get_json(c, "/api/state")["operator"]["estop"];
        return estop.is_object() && estop.value("engaged", false);
      },
      10s))
      << estop.dump();
  EXPECT_NE(estop.value("reason", "").find("console test"), std::string::npos) << estop.dump();
  console.signal(SIGINT);
  EXPECT_EQ(console.wait_exit(20s), 0);
  flight.signal(SIGINT);
  flight.wait_exit(30s);
}
