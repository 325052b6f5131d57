// Lab sessions and external backends, end to end through `spacemind run`:
// - a lab session on the AGV emulator: deployment/lab.xml (no simulator of its own) against a
//   redis-server and sm-sim --flavour agv started outside it, the lab task routed to the lab's
//   skills, every motion approved by a scripted operator (`spacemind operator script`), one denial
//   the model reads, an e-stop in the middle of a motion (the emulator stops, and stands still until
//   the release), and the operator's verdict in summary.json;
// - deployment/ue5.xml against a simulator with its own redis-server started outside the
//   deployment, as if on another machine, writing only the reference contract's truth fields.
// The stand-in pilot flies (rule-based, NOT a VLM): these tests check the system, not a model.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include <nlohmann/json.hpp>

#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// A folder for the test's own files; the episode's folder is <it>/episode (spacemind run makes it).
fs::path fresh_dir(const std::string& name) { return fs::path(sm::test::write_temp_file(name + "/.keep", "")).parent_path(); }

std::vector<json> read_jsonl(const fs::path& p) {
  std::vector<json> out;
  std::ifstream in(p);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(json::parse(l, nullptr, false));
  return out;
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return in ? json::parse(in, nullptr, false) : json();
}

std::string tail_of(const fs::path& p, std::size_t n = 4000) {
  std::ifstream in(p);
  std::string s((std::istreambuf_iterator<char>(in)), {});
  return s.size() > n ? s.substr(s.size() - n) : s;
}

}  // namespace

TEST(LabSession, AScriptedOperatorApprovesDeniesStopsMidMotionAndEntersTheVerdict) {
  sm::test::RedisServer redis;  // the lab's Redis, outside the deployment
  const fs::path base = fresh_dir("lab-session"), dir = base / "episode";
  const int domain = sm::test::unique_domain();
  // the emulated robot: a streaming camera at 10 Hz, open-loop timed motion with latency and an
  // acceleration limit, the e-stop input, the 1 m CAPSTONE mock-up
  sm::test::Subprocess sim({sm::test::sim_exe(),
                            "--redis-port",
                            std::to_string(redis.port()),
                            "--flavour",
                            "agv",
                            "--satellite",
                            "CAPSTONE",
                            "--task",
                            "lab-rendezvous",
                            "--camera",
                            "320x240",
                            "--fov",
                            "86",
                            "--mockup-diameter-m",
                            "1.0",
                            "--publish-hz",
                            "10",
                            "--render-threads",
                            "1",
                            "--command-latency-s",
                            "0.05",
                            "--agv-accel-mps2",
                            "1.0",
                            "--truth-log",
                            (base / "emulator-truth.jsonl").string()});
  // whatever the robot's pose does, as the gateway puts it on the bus (the test's own observer)
  sm::bus::Participant observer({domain, "lab-session-test", ""});
  std::mutex mu;
  std::map<std::uint64_t, std::array<double, 3>> poses;  // receive time (ns) -> servicer position
  sm::bus::Reader<sm::PoseTruth> truth(observer, sm::topics::kPoseTruth, sm::bus::QosPreset::State, [&](const sm::PoseTruth& t) {
    std::lock_guard<std::mutex> l(mu);
    const auto& p = t.servicer_position();
    poses[sm::bus::now_ns()] = {p.x(), p.y(), p.z()};
  });

  sm::test::Subprocess op({sm::test::spacemind_exe(), "operator", "script",
                           sm::test::source_dir() + "/tests/data/lab/operator-session.json", "--domain", std::to_string(domain),
                           "--duration", "170", "--measure-from-truth", "--band", "0.5,1.5"});
  sm::test::Subprocess run({sm::test::spacemind_exe(), "run", "--deployment", sm::test::source_dir() + "/deployment/lab.xml", "--domain",
                            std::to_string(domain), "--out", dir.string(), "--task", "lab-rendezvous", "--satellite", "CAPSTONE",
                            "--max-wall-s", "170", "--set", "redis_port=" + std::to_string(redis.port()), "--set", "standin_latency=0.2"});
  const int rc = run.wait_exit(200s);
  if (rc != 0) op.signal(SIGTERM);
  const int op_rc = op.wait_exit(30s);
  const std::string why = run.output() + "\n--- operator ---\n" + op.output() + "\n--- launch.log ---\n" + tail_of(dir / "launch.log");
  ASSERT_EQ(rc, 0) << why;
  EXPECT_EQ(op_rc, 0) << why;

  // the lab task, routed to the lab's skills
  const json summary = read_json(dir / "summary.json");
  ASSERT_TRUE(summary.is_object()) << why;
  EXPECT_EQ(summary["task"], "lab-rendezvous");
  EXPECT_EQ(summary["route"]["task_skill"], "lab-task-approach-front") << summary.dump(2);
  EXPECT_EQ(summary["tool_profile"], "lab_nav_minimal");

  // the operator's verdict, marked as such, with the distance the (scripted) operator measured
  EXPECT_EQ(summary["verdict_source"], "operator") << summary.dump(2);
  EXPECT_EQ(summary["operator"], "spacemind operator (scripted operator (CI lab session))");
  EXPECT_EQ(summary["distance_source"], "operator_measured");
  ASSERT_TRUE(summary["final_surface_distance_m"].is_number()) << summary.dump(2);
  const double d = summary["final_surface_distance_m"];
  EXPECT_EQ(summary["success"], d >= 0.5 && d <= 1.5) << summary.dump(2);
  EXPECT_EQ(summary["success"], true) << "the stand-in should hold about 1 m from the mock-up\n" << summary.dump(2) << why;
  EXPECT_TRUE(summary.contains("referee_check")) << "what the referee could say itself stays beside the operator's verdict";

  // one denial, read by the model: the step after it says so and moves less
  const auto steps = read_jsonl(dir / "steps.jsonl");
  ASSERT_GE(steps.size(), 4u) << why;
  int denied = -1, interrupted = -1;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::string result = steps[i].value("result", json()).dump();
    if (denied < 0 && result.find("Denied by the operator") != std::string::npos) denied = static_cast<int>(i);
    if (interrupted < 0 && result.find("INTERRUPTED") != std::string::npos) interrupted = static_cast<int>(i);
  }
  ASSERT_GE(denied, 0) << "no step shows the operator's denial\n" << why;
  ASSERT_LT(denied + 1, static_cast<int>(steps.size()));
  const json& after = steps[denied + 1];
  EXPECT_NE(after.dump().find("operator denied my last move"), std::string::npos) << "the model did not read the denial: " << after.dump(2);
  EXPECT_LT(std::abs(after["arguments"].value("dx", 1.0)), std::abs(steps[denied]["arguments"].value("dx", 0.0)));

  // the e-stop mid-motion: the motion under way was interrupted, the emulator stopped within the
  // latency it printed, and stood still until the release
  ASSERT_GE(interrupted, 0) << "no motion was interrupted by the e-stop\n" << why;
  const auto latency_at = op.output().find("e-stop latency: control engaged it");
  EXPECT_NE(latency_at, std::string::npos) << op.output();
  if (latency_at != std::string::npos)  // the figures, for the record
    std::printf("%s\n", op.output().substr(latency_at, op.output().find('\n', latency_at) - latency_at).c_str());
  std::uint64_t stop_ns = 0, release_ns = 0;
  double received_after_ms = -1, halt_after_ms = -1;
  for (const auto& e : read_jsonl(base / "emulator-truth.jsonl")) {
    if (e.value("kind", "") == "estop" && !stop_ns) {
      stop_ns = e["stamp_ns"];
      received_after_ms = e["received_after_ms"].is_number() ? e["received_after_ms"].get<double>() : -1;
      halt_after_ms = e["halt_after_ms"];
    }
    if (e.value("kind", "") == "estop_released" && stop_ns && !release_ns) release_ns = e["stamp_ns"];
  }
  ASSERT_GT(stop_ns, 0u) << "the emulator never received topic.stop\n" << sim.output();
  ASSERT_GT(release_ns, stop_ns) << sim.output();
  EXPECT_GE(received_after_ms, 0);
  EXPECT_LT(received_after_ms, 500) << "from control engaging it to the robot: " << received_after_ms << " ms";
  EXPECT_LT(halt_after_ms, 400) << "braking at 1 m/s^2 from at most 0.3 m/s takes at most 300 ms";
  std::printf("emulator: topic.stop received %.1f ms after control engaged the e-stop, halted %.0f ms after that\n", received_after_ms,
              halt_after_ms);
  // the robot's position after it halted (plus one frame's trip through Redis and the gateway)
  // until the release: it does not move
  std::vector<std::array<double, 3>> still;
  {
    std::lock_guard<std::mutex> l(mu);
    const std::uint64_t from = stop_ns + static_cast<std::uint64_t>((halt_after_ms + 250) * 1e6);
    for (auto it = poses.lower_bound(from); it != poses.end() && it->first < release_ns; ++it) still.push_back(it->second);
  }
  ASSERT_GE(still.size(), 3u) << "too few frames between the halt and the release";
  for (const auto& p : still)
    EXPECT_NEAR(std::hypot(p[0] - still.front()[0], p[1] - still.front()[1]), 0.0, 1e-3) << "the robot moved while the e-stop was engaged";
}

TEST(ExternalBackend, TheUe5DeploymentFliesAgainstASimulatorStartedOutsideIt) {
  // "another machine": its own redis-server and simulator, started here, not by the deployment,
  // writing only the contract's truth fields (no surface distance, no contact signal)
  sm::test::RedisServer redis;
  sm::test::Subprocess sim({sm::test::sim_exe(), "--redis-port", std::to_string(redis.port()), "--flavour", "airsim", "--satellite",
                            "CAPSTONE", "--task", "rendezvous-hold-front", "--render-threads", "1", "--truth-fields", "contract"});
  const fs::path dir = fresh_dir("ue5-external") / "episode";
  const int domain = sm::test::unique_domain();
  sm::test::Subprocess run({sm::test::spacemind_exe(), "run", "--deployment", sm::test::source_dir() + "/deployment/ue5.xml", "--domain",
                            std::to_string(domain), "--out", dir.string(), "--task", "rendezvous-hold-front", "--satellite", "CAPSTONE",
                            "--set", "redis_port=" + std::to_string(redis.port())});
  const int rc = run.wait_exit(180s);
  const std::string why = run.output() + "\n--- launch.log ---\n" + tail_of(dir / "launch.log") + "\n--- sim ---\n" + sim.output();
  ASSERT_EQ(rc, 0) << why;
  // the deployment started neither a redis-server nor a simulator of its own
  const std::string log = tail_of(dir / "launch.log", 1u << 20);
  EXPECT_EQ(log.find("redis-server"), std::string::npos) << log.substr(0, 3000);
  EXPECT_EQ(log.find("sm-sim"), std::string::npos) << log.substr(0, 3000);
  const json summary = read_json(dir / "summary.json");
  ASSERT_TRUE(summary.is_object()) << why;
  EXPECT_EQ(summary["success"], true) << summary.dump(2);
  EXPECT_EQ(summary["verdict_source"], "referee");
  EXPECT_EQ(summary["distance_source"], "lidar_nearest") << "contract-only truth has no surface distance";
  EXPECT_TRUE(summary["collisions"].is_null()) << "contract-only truth has no contact signal";
  EXPECT_NE(summary.value("truth_basis", "").find("contract-only"), std::string::npos) << summary.dump(2);
}
