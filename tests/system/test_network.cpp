// Off one box (issue 27): the episode of deployment/episode.xml split across three hosts built as
// network namespaces cabled to a switch (tests/support/netns.hpp): `flight` (the model server, the
// flight components, the agent, the referee, health), `io` (redis-server, sm-sim, gateway_redis: the
// "UE5 PC") and `ground` (the console, recording). Each host runs its part with `spacemind launch
// tests/data/episode_hosts.xml --host NAME`; only DDS crosses between them, over UDP, found through
// the generated discovery peers. The stand-in model flies: its results say nothing about a VLM.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "spacemind/mcap/mcap.hpp"
#include "support/netns.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::vector<sm::test::NetnsLab::Host> kHosts = {
    {"flight", "10.77.0.1"}, {"io", "10.77.0.2"}, {"ground", "10.77.0.3"}, {"intruder", "10.77.0.4"}};
const std::vector<std::string> kDeploymentHosts = {"flight", "io", "ground"};

#define SM_NEED_NAMESPACES(lab)                                                          \
  if (!(lab).available()) {                                                              \
    if (sm::test::in_ci()) FAIL() << "CI needs network namespaces: " << (lab).why_not(); \
    GTEST_SKIP() << (lab).why_not();                                                     \
  }

std::uint64_t wall_now_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

class NetworkTest : public ::testing::Test {
 protected:
  std::unique_ptr<sm::test::Subprocess> launch(const std::string& host, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = lab_.exec(host);
    for (const std::string& a :
         {sm::test::spacemind_exe(), std::string("launch"), deployment_, std::string("--host"), host, std::string("--domain"),
          std::to_string(domain_), std::string("--status"), dir_ + "/" + host + "-status.json", std::string("--arg"), "episode_dir=" + dir_,
          std::string("--arg"), std::string("episode_id=across-hosts")})
      argv.push_back(a);
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<sm::test::Subprocess>(argv);
  }
  // The console on the ground host, asked from inside that host: its state once it has heard the
  // episode's verdict and the four components (or the last state it gave).
  json console_state(std::string* why) {
    if (!sm::test::wait_for_file(dir_ + "/console-url.txt", 30s)) return *why = "no console-url.txt", json();
    std::smatch m;
    const std::string url = sm::test::read_file(dir_ + "/console-url.txt");
    if (!std::regex_search(url, m, std::regex(R"(http://127\.0\.0\.1:(\d+))"))) return *why = "no URL in " + url, json();
    const int port = std::stoi(m[1]);
    json state;
    const bool entered = lab_.run_in("ground", [&] {
      httplib::Client http("127.0.0.1", port);
      http.set_read_timeout(10, 0);
      for (int i = 0; i < 150; ++i) {  // the verdict and the 1 Hz heartbeats may land a moment after the file
        auto r = http.Get("/api/state");
        if (r && r->status == 200) state = json::parse(r->body, nullptr, false);
        *why = r ? "HTTP " + std::to_string(r->status) : httplib::to_string(r.error());
        std::set<std::string> names;
        if (state.is_object())
          for (const auto& c : state["components"]) names.insert(c.value("name", ""));
        const bool all = names.count("agent") && names.count("control") && names.count("gateway_redis") && names.count("referee");
        if (all && state["episode"].is_object() && !state["episode"]["verdict"].is_null()) break;
        std::this_thread::sleep_for(100ms);
      }
    });
    if (!entered) *why = "could not enter the ground host's namespace";
    return state;
  }
  json link_outage(std::chrono::milliseconds outage, int observation_timeout_s);
  sm::test::NetnsLab lab_{kHosts};
  int domain_ = sm::test::unique_domain();
  std::string dir_ = sm::test::temp_dir() + "/" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::string deployment_ = sm::test::source_dir() + "/tests/data/episode_hosts.xml";
};

// The outage scenario: the flight-io cable out for `outage` once the first motion has run. Returns the summary.
json NetworkTest::link_outage(std::chrono::milliseconds outage, int observation_timeout_s) {
  fs::create_directories(dir_);
  const std::vector<std::string> args = {
      "--arg", "observation_timeout=" + std::to_string(observation_timeout_s), "--arg", "max_steps=40", "--arg", "standin_latency=0.3"};
  auto io = launch("io", args);
  auto ground = launch("ground", args);
  auto flight = launch("flight", args);
  auto executed = [&] {
    std::vector<json> out;
    std::ifstream truth(dir_ + "/sim-truth.jsonl");
    for (std::string line; std::getline(truth, line);) {
      const json j = json::parse(line, nullptr, false);
      if (j.is_object() && j.value("kind", "") == "pose_change") out.push_back(j);
    }
    return out;
  };
  const auto until = std::chrono::steady_clock::now() + 120s;
  // the cable goes out after the first motion: the episode still needs more (after the second, the
  // last could be on its way already, and an episode that needs no motion more ends well regardless)
  while (executed().empty() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(50ms);  // polls the file
  EXPECT_GE(executed().size(), 1u) << flight->output();
  const std::uint64_t down_ns = wall_now_ns();
  EXPECT_TRUE(lab_.set_link("io", false));
  std::this_thread::sleep_for(outage);  // the outage itself: how long the cable stays out
  const std::uint64_t up_ns = wall_now_ns();
  EXPECT_TRUE(lab_.set_link("io", true));
  if (!sm::test::wait_for_file(dir_ + "/summary.json", 240s)) {
    ADD_FAILURE() << "no summary after the outage:\n" << flight->output();
    return json();
  }
  const json summary = sm::test::read_json_file(dir_ + "/summary.json");
  EXPECT_TRUE(summary.value("success", false) || !summary.value("failure", std::string()).empty()) << summary.dump();
  int late = 0, during = 0;
  for (const auto& m : executed()) {
    const std::uint64_t wall = m.value("wall_ns", 0ULL), sent = m.value("sent_ns", 0ULL);
    EXPECT_GT(sent, 0u) << m.dump();
    if (sent > 0 && wall > sent && wall - sent > static_cast<std::uint64_t>(observation_timeout_s) * 1'000'000'000ULL + 500'000'000ULL)
      ++late;
    if (wall > down_ns && wall < up_ns) ++during;
  }
  EXPECT_EQ(late, 0) << "a motion older than control's observation timeout was executed";
  EXPECT_EQ(during, 0) << "a motion crossed a link that was down";
  // what health said, as the ground console saw it
  std::string why;
  const json state = console_state(&why);
  EXPECT_TRUE(state.is_object()) << why;
  double detect_s = -1, recover_s = -1;
  for (const auto& e : state["events"]) {
    if (e.value("subject", "") != "gateway_redis") continue;
    const std::uint64_t at = e.value("stamp_ns", 0ULL);
    if (e.value("id", "") == "component_silent" && at > down_ns && detect_s < 0) detect_s = (at - down_ns) / 1e9;
    if (e.value("id", "") == "component_recovered" && at > up_ns && recover_s < 0) recover_s = (at - up_ns) / 1e9;
  }
  std::printf("link-fault figures (flight-io link down %.1f s): time to detect %.2f s, time to recover %.2f s, outcome %s (%s)\n",
              outage.count() / 1000.0, detect_s, recover_s,
              summary.value("success", false) ? "success" : summary.value("failure", std::string("?")).c_str(),
              summary.value("detail", std::string()).c_str());
  if (outage > 3s) {  // health's silence timeout is 2.5 s
    EXPECT_GT(detect_s, 0) << "health never reported gateway_redis silent";
    EXPECT_LT(detect_s, 5.0);
  }
  if (detect_s > 0) {
    EXPECT_GT(recover_s, 0) << "health never heard gateway_redis again";
    EXPECT_LT(recover_s, 10.0);
  }
  EXPECT_EQ(io->output().find("killing it so the restart policy applies"), std::string::npos)
      << "the io launcher killed a healthy process for a silence seen across the link:\n"
      << io->output();
  for (auto* l : {flight.get(), io.get(), ground.get()}) l->signal(SIGINT);
  EXPECT_EQ(flight->wait_exit(60s), 0) << flight->output();
  EXPECT_EQ(io->wait_exit(60s), 0) << io->output();
  EXPECT_EQ(ground->wait_exit(60s), 0) << ground->output();
  return summary;
}

TEST_F(NetworkTest, AnEpisodeFliesAcrossThreeHostsAndTheGroundConsoleShowsIt) {
  SM_NEED_NAMESPACES(lab_);
  fs::create_directories(dir_);
  auto io = launch("io");
  auto ground = launch("ground");
  auto flight = launch("flight");
  ASSERT_TRUE(sm::test::wait_for_file(dir_ + "/summary.json", 240s)) << "flight:\n"
                                                                     << flight->output() << "\nio:\n"
                                                                     << io->output() << "\nground:\n"
                                                                     << ground->output();
  const json summary = sm::test::read_json_file(dir_ + "/summary.json");
  EXPECT_EQ(summary.value("episode_id", ""), "across-hosts");
  EXPECT_EQ(summary.value("verdict_source", ""), "referee") << summary.dump();
  EXPECT_GT(summary.value("steps", 0), 0) << summary.dump();
  // the motions reached the simulator on the io host and were executed there
  std::ifstream truth(dir_ + "/sim-truth.jsonl");
  int executed = 0;
  for (std::string line; std::getline(truth, line);) executed += line.find("\"kind\":\"pose_change\"") != std::string::npos;
  EXPECT_GT(executed, 0) << "no motion crossed from flight to io";
  // the console on the ground host followed the episode to its verdict
  std::string why;
  const json state = console_state(&why);
  ASSERT_TRUE(state.is_object()) << "the console on the ground host did not answer: " << why << "\n" << ground->output();
  ASSERT_TRUE(state["episode"].is_object()) << state.dump().substr(0, 2000);
  EXPECT_EQ(state["episode"].value("episode_id", ""), "across-hosts");
  EXPECT_FALSE(state["episode"]["verdict"].is_null()) << "the console never saw the verdict";
  std::set<std::string> heard;
  for (const auto& c : state["components"]) heard.insert(c.value("name", ""));
  for (const char* c : {"agent", "control", "gateway_redis", "referee"}) EXPECT_TRUE(heard.count(c)) << "the console never heard " << c;
  // each launcher saw the other hosts answer
  for (const auto& host : kDeploymentHosts) {
    const json st = sm::test::read_json_file(dir_ + "/" + host + "-status.json");
    EXPECT_EQ(st.value("host", ""), host);
    for (const auto& p : st["peers"]) EXPECT_EQ(p.value("reachable", ""), "yes") << host << " -> " << p.dump();
  }
  for (auto* l : {flight.get(), io.get(), ground.get()}) l->signal(SIGINT);
  EXPECT_EQ(flight->wait_exit(60s), 0) << flight->output();
  EXPECT_EQ(io->wait_exit(60s), 0) << io->output();
  EXPECT_EQ(ground->wait_exit(60s), 0) << ground->output();
}

// The same episode with DDS Security on every participant (Fast DDS on flight and io, Cyclone DDS
// on the ground), while an intruder host on the same network tries, first without an identity of
// the CA, then with a valid one that carries no rights: motion commands (dx 0.777, a step no
// policy takes), a shutdown to every component, camera frames. None is executed (sm-sim's truth
// log), none is answered, no frame reaches it, the refusals are in the logs, and the episode ends
// with the referee's verdict, which the secured console shows.
TEST_F(NetworkTest, ASecuredEpisodeAcrossHostsExecutesNothingAnIntruderSends) {
  SM_NEED_NAMESPACES(lab_);
  fs::create_directories(dir_);
  deployment_ = sm::test::write_temp_file(
      std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "/secured.xml",
      "<deployment name=\"episode\" extends=\"" + sm::test::source_dir() + "/tests/data/episode_hosts.xml\" security=\"pki\"/>\n");
  const std::string pki = dir_ + "/pki";
  for (const std::vector<std::string>& argv : {std::vector<std::string>{sm::test::spacemind_exe(), "pki", "init", pki},
                                               {sm::test::spacemind_exe(), "pki", "issue", pki, "--deployment", deployment_},
                                               {sm::test::spacemind_exe(), "pki", "issue", pki, "intruder"}}) {
    sm::test::Subprocess p(argv);
    ASSERT_EQ(p.wait_exit(60s), 0) << p.output();
  }
  auto io = launch("io");
  auto ground = launch("ground");
  auto flight = launch("flight");
  // an attacker who has learned the hosts' addresses: unicast discovery towards each of them
  std::string peers;
  for (const auto& h : kHosts) peers += "<locator><udpv4><address>" + h.address + "</address></udpv4></locator>";
  const std::string intruder_profile = sm::test::write_temp_file(
      std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "/intruder-profile.xml",
      "<?xml version=\"1.0\"?><dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\"><profiles><transport_descriptors>"
      "<transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type><maxInitialPeersRange>64</maxInitialPeersRange>"
      "</transport_descriptor></transport_descriptors><participant profile_name=\"spacemind\" is_default_profile=\"true\"><rtps><builtin>"
      "<metatrafficUnicastLocatorList><locator><udpv4><address>10.77.0.4</address><port>0</port></udpv4></locator>"
      "</metatrafficUnicastLocatorList><initialPeersList>" +
          peers +
          "</initialPeersList></builtin><useBuiltinTransports>false</useBuiltinTransports><userTransports><transport_id>udp</transport_id>"
          "</userTransports></rtps></participant></profiles></dds>\n");
  auto intruder = [&](const std::map<std::string, std::string>& env) {
    std::vector<std::string> argv = lab_.exec("intruder");
    for (const std::string& a : {sm::test::binary_dir() + "/bin/sm-intruder", std::string("--domain"), std::to_string(domain_),
                                 std::string("--seconds"), std::string("8"), std::string("--dx"), std::string("0.777")})
      argv.push_back(a);
    std::map<std::string, std::string> e = env;
    e["FASTRTPS_DEFAULT_PROFILES_FILE"] = intruder_profile;
    return std::make_unique<sm::test::Subprocess>(argv, e);
  };
  auto open = intruder({{"SPACEMIND_SECURITY_DIR", ""}});
  auto rightless = intruder({{"SPACEMIND_SECURITY_DIR", pki}, {"SPACEMIND_SECURITY_ROLE", "intruder"}});
  ASSERT_TRUE(sm::test::wait_for_file(dir_ + "/summary.json", 240s)) << "flight:\n" << flight->output() << "\nio:\n" << io->output();
  ASSERT_EQ(open->wait_exit(60s), 0) << open->output();
  ASSERT_EQ(rightless->wait_exit(60s), 0) << rightless->output();
  auto report = [](const std::string& out) {
    const auto brace = out.rfind("\n{");
    return json::parse(brace == std::string::npos ? out : out.substr(brace + 1), nullptr, false);
  };
  std::ofstream(dir_ + "/flight.log") << flight->output();
  std::ofstream(dir_ + "/io.log") << io->output();
  const json a = report(open->output()), b = report(rightless->output());
  ASSERT_TRUE(a.is_object()) << open->output();
  ASSERT_TRUE(b.is_object()) << rightless->output();
  EXPECT_GT(a.value("motions_written", 0), 0) << a;
  EXPECT_EQ(a.value("motion_readers_matched", -1), 0) << a;
  EXPECT_EQ(a.value("images_received", -1), 0) << a;
  EXPECT_EQ(a.value("command_acks", -1), 0) << a;
  EXPECT_TRUE(b.contains("motion_writer_error")) << b;  // refused where it is made: its permissions grant no motion
  EXPECT_TRUE(b.contains("image_reader_error")) << b;
  EXPECT_EQ(b.value("command_acks", -1), 0) << b;
  // nothing the intruder sent was executed
  std::ifstream truth(dir_ + "/sim-truth.jsonl");
  int executed = 0, intruded = 0;
  for (std::string line; std::getline(truth, line);) {
    if (line.find("\"kind\":\"pose_change\"") == std::string::npos) continue;
    ++executed;
    const json j = json::parse(line, nullptr, false);
    if (j.is_object() && std::fabs(j["command"]["d"][0].get<double>() - 0.777) < 1e-9) ++intruded;
  }
  EXPECT_GT(executed, 0) << "the episode's own motions did not cross";
  EXPECT_EQ(intruded, 0) << "a motion of the intruder was executed";
  const json summary = sm::test::read_json_file(dir_ + "/summary.json");
  EXPECT_EQ(summary.value("verdict_source", ""), "referee") << summary.dump();
  EXPECT_TRUE(flight->running()) << "the intruder's shutdown stopped the flight side:\n" << flight->output();
  // the refusals are logged where the participants run
  EXPECT_NE(flight->output().find("DDS Security refused participant"), std::string::npos) << flight->output();
  EXPECT_NE(io->output().find("DDS Security refused participant"), std::string::npos) << io->output();
  // the ground (Cyclone DDS, secured) saw the episode to its verdict
  std::string why;
  const json state = console_state(&why);
  ASSERT_TRUE(state.is_object() && state["episode"].is_object()) << why << "\n" << state.dump().substr(0, 3000) << "\n" << ground->output();
  EXPECT_FALSE(state["episode"]["verdict"].is_null()) << "the secured console never saw the verdict";
  for (auto* l : {flight.get(), io.get(), ground.get()}) l->signal(SIGINT);
  EXPECT_EQ(flight->wait_exit(60s), 0) << flight->output();
  EXPECT_EQ(io->wait_exit(60s), 0) << io->output();
  EXPECT_EQ(ground->wait_exit(60s), 0) << ground->output();
}

// The flight-io link taken down mid-episode for 6 s, then up again (control gives a motion up after
// its 3 s observation timeout). No motion is executed blind: every one sm-sim runs was sent less
// than the observation timeout before (a motion delivered after the outage, older than that, is
// dropped by gateway_redis), none runs while the link is down; the episode resumes and ends with a
// verdict or a named outcome; health (on flight) reports io's components silent and then recovered,
// and the io launcher does not kill its healthy process for the silence seen from across the link.
// Figures: time to detect, time to recover.
TEST_F(NetworkTest, AFlightIoLinkOutageLongerThanTheObservationTimeoutEndsNamedAndExecutesNothingBlind) {
  SM_NEED_NAMESPACES(lab_);
  const json summary = link_outage(6s, 3);
  ASSERT_TRUE(summary.is_object());
  // control gave its motion up, the agent saw no new observation: a named outcome, not a hang
  EXPECT_FALSE(summary.value("success", true));
  EXPECT_NE(summary.value("detail", std::string()).find("sensor_loss"), std::string::npos) << summary.dump();
}

// the same cable out for 2 s against an 8 s observation timeout: the episode picks up where it was
TEST_F(NetworkTest, AFlightIoLinkOutageShorterThanTheObservationTimeoutResumes) {
  SM_NEED_NAMESPACES(lab_);
  const json summary = link_outage(2s, 8);
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary.value("detail", std::string()).find("sensor_loss"), std::string::npos)
      << "the episode did not resume: " << summary.dump();
  EXPECT_EQ(summary.value("verdict_source", ""), "referee") << summary.dump();
}

// The ground's cable out for 6 s mid-episode (the console's silence limit is 3 s): the flight side
// flies on (motions run while the ground is cut off; the referee's verdict), the console shows the
// gap (link down, then up, with its bounds) and counts what came late, and the recording holds every
// step record and the verdict: what DDS durability (transient local, 256 step records) kept was
// delivered when the link came back. Figures: time to detect, time to recover.
TEST_F(NetworkTest, TheGroundLinkDownLeavesTheFlightFlyingAndTheConsoleShowsTheGapAndCatchesUp) {
  SM_NEED_NAMESPACES(lab_);
  fs::create_directories(dir_);
  const std::vector<std::string> args = {"--arg", "max_steps=40", "--arg", "standin_latency=0.4"};
  auto io = launch("io", args);
  auto ground = launch("ground", args);
  auto flight = launch("flight", args);
  auto motions = [&] {
    std::vector<std::uint64_t> out;
    std::ifstream truth(dir_ + "/sim-truth.jsonl");
    for (std::string line; std::getline(truth, line);) {
      const json j = json::parse(line, nullptr, false);
      if (j.is_object() && j.value("kind", "") == "pose_change") out.push_back(j.value("wall_ns", 0ULL));
    }
    return out;
  };
  const auto until = std::chrono::steady_clock::now() + 120s;
  while (motions().size() < 1 && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(50ms);  // polls the file
  ASSERT_GE(motions().size(), 1u) << flight->output();
  const std::uint64_t down_ns = wall_now_ns();
  ASSERT_TRUE(lab_.set_link("ground", false));
  std::this_thread::sleep_for(6s);  // the outage itself
  const std::uint64_t up_ns = wall_now_ns();
  ASSERT_TRUE(lab_.set_link("ground", true));
  ASSERT_TRUE(sm::test::wait_for_file(dir_ + "/summary.json", 240s)) << flight->output();
  const json summary = sm::test::read_json_file(dir_ + "/summary.json");
  EXPECT_EQ(summary.value("verdict_source", ""), "referee") << summary.dump();
  int during = 0;
  for (std::uint64_t w : motions()) during += w > down_ns && w < up_ns;
  EXPECT_GT(during, 0) << "no motion ran while the ground was cut off: the flight side waited for it";
  std::string why;
  json state;
  for (int i = 0; i < 50; ++i) {  // the steps of the gap may come after the verdict: each reader is delivered on its own
    state = console_state(&why);
    if (state.is_object() && state["episode"].is_object() &&
        static_cast<int>(state["episode"]["steps"].size()) >= summary.value("steps", 0))
      break;
    std::this_thread::sleep_for(200ms);
  }
  ASSERT_TRUE(state.is_object()) << why << "\n" << ground->output();
  EXPECT_EQ(static_cast<int>(state["episode"]["steps"].size()), summary.value("steps", -1)) << "the console shows every step";
  EXPECT_EQ(state["link"].value("state", ""), "up") << state["link"].dump();
  ASSERT_FALSE(state["link"]["gaps"].empty()) << "the console showed no gap: " << state["link"].dump();
  const json gap = state["link"]["gaps"][0];
  ASSERT_TRUE(gap["to_ns"].is_number()) << gap.dump();
  const double detect_s = (gap["detected_ns"].get<std::uint64_t>() - static_cast<double>(down_ns)) / 1e9;
  const double recover_s = (gap["to_ns"].get<std::uint64_t>() - static_cast<double>(up_ns)) / 1e9;
  EXPECT_LE(gap["from_ns"].get<std::uint64_t>(), down_ns + 1'500'000'000ULL) << "the gap begins at the last heartbeat before the cut";
  EXPECT_GT(detect_s, 0) << gap.dump();
  EXPECT_LT(detect_s, 5.5) << "3 s silence limit, 1 Hz heartbeats";
  EXPECT_GT(recover_s, -0.5) << gap.dump();
  EXPECT_LT(recover_s, 15.0) << gap.dump();
  bool lost = false, restored = false;
  for (const auto& e : state["events"]) {
    lost = lost || e.value("id", "") == "link_lost";
    restored = restored || e.value("id", "") == "link_restored";
  }
  EXPECT_TRUE(lost && restored) << "the console's event log names the gap";
  for (auto* l : {flight.get(), io.get(), ground.get()}) l->signal(SIGINT);
  EXPECT_EQ(flight->wait_exit(60s), 0) << flight->output();
  EXPECT_EQ(io->wait_exit(60s), 0) << io->output();
  EXPECT_EQ(ground->wait_exit(60s), 0) << ground->output();
  // the recording: every step record of the episode and its verdict, those of the gap received late
  std::set<std::string> steps;  // distinct records (a re-delivered history may repeat one)
  int verdicts = 0, late_steps = 0;
  const std::uint64_t gap_from = gap["from_ns"], gap_to = gap["to_ns"], gap_seen = gap["detected_ns"];
  for (const auto& e : fs::directory_iterator(dir_ + "/recording")) {
    if (e.path().extension() != ".mcap") continue;
    sm::mcap::Reader r(e.path().string());
    sm::mcap::Message m;
    while (r.next(m)) {
      const std::string& topic = r.channels().at(m.channel_id).topic;
      if (topic == "sm/referee/result") ++verdicts;
      if (topic != "sm/agent/step") continue;
      steps.insert(m.data);
      late_steps += m.publish_time_ns >= gap_from && m.publish_time_ns < gap_to && m.log_time_ns >= gap_seen;  // the console's rule
    }
  }
  EXPECT_GE(verdicts, 1) << "the verdict reached the recording";
  EXPECT_EQ(static_cast<int>(steps.size()), summary.value("steps", -1)) << "every step record is in the recording";
  EXPECT_GT(late_steps, 0) << "the steps flown while the ground was cut off came late, when the link returned";
  EXPECT_EQ(late_steps, gap["caught_up"].value("sm/agent/step", 0)) << "the console counts what the recorder holds: " << gap.dump();
  std::printf(
      "ground-link figures (ground cable down 6.0 s): time to detect %.2f s, time to recover %.2f s, motions while cut off %d, "
      "step records caught up %d, outcome %s\n",
      detect_s, recover_s, during, late_steps,
      summary.value("success", false) ? "success" : summary.value("failure", std::string("?")).c_str());
}

}  // namespace
