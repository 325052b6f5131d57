// Off one box (issue 27): the episode of deployment/episode.xml split across three hosts built as
// network namespaces cabled to a switch (tests/support/netns.hpp): `flight` (the model server, the
// flight components, the agent, the referee, health), `io` (redis-server, sm-sim, gateway_redis: the
// "UE5 PC") and `ground` (the console, recording). Each host runs its part with `spacemind launch
// tests/data/episode_hosts.xml --host NAME`; only DDS crosses between them, over UDP, found through
// the generated discovery peers. The stand-in model flies: its results say nothing about a VLM.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "support/netns.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::vector<sm::test::NetnsLab::Host> kHosts = {{"flight", "10.77.0.1"}, {"io", "10.77.0.2"}, {"ground", "10.77.0.3"}};

#define SM_NEED_NAMESPACES(lab)                                                          \
  if (!(lab).available()) {                                                              \
    if (sm::test::in_ci()) FAIL() << "CI needs network namespaces: " << (lab).why_not(); \
    GTEST_SKIP() << (lab).why_not();                                                     \
  }

class NetworkTest : public ::testing::Test {
 protected:
  std::unique_ptr<sm::test::Subprocess> launch(const std::string& host, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = lab_.exec(host);
    for (const std::string& a :
         {sm::test::spacemind_exe(), std::string("launch"), sm::test::source_dir() + "/tests/data/episode_hosts.xml", std::string("--host"),
          host, std::string("--domain"), std::to_string(domain_), std::string("--status"), dir_ + "/" + host + "-status.json",
          std::string("--arg"), "episode_dir=" + dir_, std::string("--arg"), std::string("episode_id=across-hosts")})
      argv.push_back(a);
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<sm::test::Subprocess>(argv);
  }
  sm::test::NetnsLab lab_{kHosts};
  int domain_ = sm::test::unique_domain();
  std::string dir_ = sm::test::temp_dir() + "/across-hosts-" + std::to_string(domain_);
};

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
  ASSERT_TRUE(sm::test::wait_for_file(dir_ + "/console-url.txt", 30s)) << ground->output();
  std::smatch m;
  const std::string url = sm::test::read_file(dir_ + "/console-url.txt");
  ASSERT_TRUE(std::regex_search(url, m, std::regex(R"(http://127\.0\.0\.1:(\d+))"))) << url;
  const int port = std::stoi(m[1]);
  json state;
  std::string http_error;
  const bool entered = lab_.run_in("ground", [&] {
    httplib::Client http("127.0.0.1", port);
    http.set_read_timeout(10, 0);
    for (int i = 0; i < 150; ++i) {  // the verdict and the 1 Hz heartbeats may land a moment after the file
      auto r = http.Get("/api/state");
      if (r && r->status == 200) state = json::parse(r->body, nullptr, false);
      http_error = r ? "HTTP " + std::to_string(r->status) + ": " + r->body.substr(0, 200) : httplib::to_string(r.error());
      std::set<std::string> names;
      if (state.is_object())
        for (const auto& c : state["components"]) names.insert(c.value("name", ""));
      const bool all = names.count("agent") && names.count("control") && names.count("gateway_redis") && names.count("referee");
      if (all && state["episode"].is_object() && !state["episode"]["verdict"].is_null()) break;
      std::this_thread::sleep_for(100ms);
    }
  });
  ASSERT_TRUE(entered) << "could not enter the ground host's namespace";
  ASSERT_TRUE(state.is_object()) << "the console on the ground host did not answer: " << http_error << "\n" << ground->output();
  ASSERT_TRUE(state["episode"].is_object()) << state.dump().substr(0, 2000);
  EXPECT_EQ(state["episode"].value("episode_id", ""), "across-hosts");
  EXPECT_FALSE(state["episode"]["verdict"].is_null()) << "the console never saw the verdict";
  std::set<std::string> heard;
  for (const auto& c : state["components"]) heard.insert(c.value("name", ""));
  for (const char* c : {"agent", "control", "gateway_redis", "referee"}) EXPECT_TRUE(heard.count(c)) << "the console never heard " << c;
  // each launcher saw the other hosts answer
  for (const auto& [host, address] : kHosts) {
    const json st = sm::test::read_json_file(dir_ + "/" + host + "-status.json");
    EXPECT_EQ(st.value("host", ""), host);
    for (const auto& p : st["peers"]) EXPECT_EQ(p.value("reachable", ""), "yes") << host << " -> " << p.dump();
  }
  for (auto* l : {flight.get(), io.get(), ground.get()}) l->signal(SIGINT);
  EXPECT_EQ(flight->wait_exit(60s), 0) << flight->output();
  EXPECT_EQ(io->wait_exit(60s), 0) << io->output();
  EXPECT_EQ(ground->wait_exit(60s), 0) << ground->output();
}

}  // namespace
