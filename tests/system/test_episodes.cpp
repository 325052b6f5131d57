// Whole episodes through `spacemind run`: redis-server, the simulator, the stand-in model, the
// gateway, every component and the referee, on a private loopback domain. The stand-in is a
// rule-based pilot, so these check the system, not a model.
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "spacemind/codec/png.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// "run an episode -> its folder" is the suite's one helper (tests/support).
using Episode = sm::test::FlownEpisode;
Episode run(const std::vector<std::string>& args, std::chrono::seconds limit = 120s, int domain = -1) {
  return sm::test::run_episode(args, limit, domain);
}
std::string why(const Episode& e) { return e.why(); }

}  // namespace

class RendezvousMatrix : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(RendezvousMatrix, SucceedsInTheBandWithTheStandIn) {
  const auto& [satellite, mode] = GetParam();
  Episode e = run({"--satellite", satellite, "--mode", mode});
  ASSERT_EQ(e.rc, 0) << why(e);
  EXPECT_EQ(e.summary["success"], true) << e.summary.dump(2);
  EXPECT_EQ(e.summary["satellite"], satellite);
  EXPECT_EQ(e.summary["mode"], mode);
  EXPECT_EQ(e.summary["collisions"], 0);
  const double d = e.summary["final_surface_distance_m"];
  EXPECT_GE(d, 1.0);
  EXPECT_LE(d, 3.0);
  EXPECT_NE(e.out.find("OUTCOME: SUCCESS"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(AllSatellitesAllModes, RendezvousMatrix,
                         ::testing::Combine(::testing::Values("CAPSTONE", "IBEX", "BioSentinel", "New_Horizons", "Huygens"),
                                            ::testing::Values("standard", "react", "prospective")),
                         [](const auto& info) { return std::get<0>(info.param) + "_" + std::get<1>(info.param); });

TEST(Episodes, TheEpisodeFolderHoldsStepsTracesFramesAndTheSummary) {
  Episode e = run({});
  ASSERT_EQ(e.rc, 0) << why(e);
  const unsigned steps = e.summary["steps"];
  ASSERT_EQ(e.steps.size(), steps) << "one record per step";
  for (unsigned i = 0; i < steps; ++i) {
    EXPECT_EQ(e.steps[i]["step"], i + 1);
    EXPECT_TRUE(e.steps[i]["range_m"].is_number()) << "the LiDAR range of the observation";
    // the framework-overhead breakdown: none at step 1, then parts that fit inside the whole
    const json& r = e.steps[i];
    if (i == 0) {
      EXPECT_TRUE(r["overhead_s"].is_null());
      continue;
    }
    ASSERT_TRUE(r["overhead_s"].is_number() && r["overhead_tool_s"].is_number() && r["overhead_client_s"].is_number() &&
                r["overhead_observe_s"].is_number() && r["overhead_capture_s"].is_number())
        << r.dump();
    const double all = r["overhead_s"], tool = r["overhead_tool_s"], capture = r["overhead_capture_s"];
    EXPECT_GT(tool, 0.0) << "the previous step moved: its motion took time";
    EXPECT_GT(capture, 0.0) << "a new frame was rendered for this step";
    EXPECT_LE(capture, all) << "the backend's capture (command -> frame at the agent) lies inside the step interval";
    EXPECT_LE(tool + double(r["overhead_client_s"]) + double(r["overhead_observe_s"]), all + 1e-3) << r.dump();
  }
  EXPECT_EQ(e.steps.back()["tool"], "terminate_navigation");
  std::ifstream trace(e.dir / "trace" / "trace.jsonl");
  std::vector<json> calls;
  for (std::string l; std::getline(trace, l);) calls.push_back(json::parse(l));
  ASSERT_GE(calls.size(), steps + 1);
  EXPECT_EQ(calls[0]["call_type"], "skill_route") << "the gateway's routing call comes first";
  EXPECT_EQ(calls[1]["call_type"], "decision");
  EXPECT_EQ(calls[1]["step"], 1);
  // one system prompt, byte-identical in every decision call of the episode (vLLM prefix caching)
  const json& first_system = calls[1]["request"]["messages"][0];
  ASSERT_EQ(first_system["role"], "system");
  int decisions = 0;
  for (const auto& c : calls)
    if (c["call_type"] == "decision") {
      ++decisions;
      EXPECT_EQ(c["request"]["messages"][0]["content"].get<std::string>(), first_system["content"].get<std::string>())
          << "step " << c["step"];
    }
  EXPECT_EQ(decisions, static_cast<int>(steps));
  EXPECT_TRUE(fs::exists(e.dir / "frames" / "step_001.png"));
  EXPECT_TRUE(fs::exists(e.dir / "launch.log"));
  // progress lines and the outcome
  EXPECT_NE(e.out.find("skills: task-rendezvous"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("step 1  set_position"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("OUTCOME: SUCCESS"), std::string::npos);
  // the same folder is not reused
  sm::test::Subprocess again({sm::test::spacemind_exe(), "run", "--out", e.dir.string()});
  EXPECT_EQ(again.wait_exit(30s), 1);
  EXPECT_NE(again.output().find("not empty"), std::string::npos);
}

// The protocol is chosen by one arg and recorded: under `paper`, C2 rendezvous starts underexposed
// (the simulator's log says so) and summary.json names the protocol and the paper's conditions;
// the default is `spacemind` with the reference code's conditions (no exposure change for a rendezvous).
TEST(Episodes, TheProtocolIsChosenByOneArgAndRecordedInTheSummary) {
  const auto paper = run({"--task", "rendezvous-hold-front", "--satellite", "CAPSTONE", "--condition", "C2", "--set", "protocol=paper"});
  ASSERT_TRUE(paper.summary.is_object()) << why(paper);
  EXPECT_EQ(paper.summary.value("protocol", ""), "paper") << paper.summary.dump();
  EXPECT_EQ(paper.summary.value("condition_set", ""), "paper");
  EXPECT_EQ(paper.summary["protocol_rows"], json::array({"initial_conditions", "delta_v", "knowledge", "motion_envelope"}))
      << "which rows of the paper's protocol produced it";
  EXPECT_NE(sm::test::read_file((paper.dir / "launch.log").string()).find("(conditions paper, exposure -2.000000 EV)"), std::string::npos)
      << "the simulator started underexposed";
  const auto ours = run({"--task", "rendezvous-hold-front", "--satellite", "CAPSTONE", "--condition", "C2"});
  ASSERT_TRUE(ours.summary.is_object()) << why(ours);
  EXPECT_EQ(ours.summary.value("protocol", ""), "spacemind");
  EXPECT_EQ(ours.summary.value("condition_set", ""), "reference-code");
  EXPECT_EQ(ours.summary["protocol_rows"], json::array());
  EXPECT_NE(sm::test::read_file((ours.dir / "launch.log").string()).find("(conditions reference-code, exposure 0.000000 EV)"),
            std::string::npos);
}

// Protocol row "delta-v" end to end, a 4 m budget from 11 m out: under `paper` the move that
// overruns it is executed and the episode then ends as delta_v_exceeded, the ledger counting
// |dx|+|dy|+|dz|; under `spacemind` that move is refused, so the ledger never passes the budget.
TEST(Episodes, UnderThePaperProtocolADeltaVOverrunEndsTheEpisodeUnderOursItIsRefused) {
  const std::vector<std::string> base = {"--task", "rendezvous-hold-front", "--satellite", "CAPSTONE", "--delta-v-budget", "4"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.begin(), base.begin(), base.end());
    return run(extra);
  };
  const auto paper = with({"--set", "protocol=paper"});
  ASSERT_TRUE(paper.summary.is_object()) << why(paper);
  EXPECT_EQ(paper.summary.value("failure", json()).dump(), "\"delta_v_exceeded\"") << paper.summary.dump();
  EXPECT_GT(paper.summary.value("delta_v_used", 0.0), 4.0) << "the overrunning move was executed";
  EXPECT_EQ(paper.summary.value("delta_v_metric", ""), "|dx|+|dy|+|dz| of the commands");
  const auto ours = with({});
  ASSERT_TRUE(ours.summary.is_object()) << why(ours);
  EXPECT_LE(ours.summary.value("delta_v_used", 99.0), 4.0) << ours.summary.dump();
  EXPECT_NE(ours.summary.value("failure", json()).dump(), "\"delta_v_exceeded\"");
  EXPECT_EQ(ours.summary.value("delta_v_metric", ""), "Euclidean length of each translation");
}

namespace {
// The mean of the brighter-than-average pixels of a trace image (what image_bright measures: the lit target).
double lit_mean(const fs::path& png) {
  const std::string bytes = sm::test::read_file(png.string());
  auto img = sm::codec::decode_png(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), nullptr);
  if (!img) return -1;
  double sum = 0, n = 0;
  std::vector<double> grey;
  for (std::size_t i = 0; i + 2 < img->pixels.size(); i += 3)
    grey.push_back(0.299 * img->pixels[i] + 0.587 * img->pixels[i + 1] + 0.114 * img->pixels[i + 2]);
  double avg = 0;
  for (double g : grey) avg += g / static_cast<double>(grey.size());
  for (double g : grey)
    if (g > avg) sum += g, ++n;
  return n > 0 ? sum / n : 0;
}
}  // namespace

// The paper's Example 2 under the paper's protocol: a C2 inspection goes underexposed; the pilot
// measures the frame with image_bright ("Too dark"), raises set_exposure, and the next frame it is
// shown is brighter (set_exposure returns with a frame taken at the new exposure), then the
// inspection proceeds to its report. The stand-in decides from the pixels and the tool results
// only: not a VLM.
TEST(Episodes, ExampleTwoADarkC2InspectionRaisesTheExposureAndTheNextFrameIsBrighter) {
  // sm-sim's -2 EV is sRGB-encoded like a camera's JPEG, which leaves these targets at a lit mean
  // of 54 to 190, above image_bright's "too dark" limit of 50; the paper's UE5 frames at -2 EV were
  // black (its tone mapping). The reference's exposure disturbance E4E (-3 EV at the third command)
  // gives the dark frame the paper shows.
  const auto e =
      run({"--task", "inspection-diagnosis", "--satellite", "CAPSTONE", "--condition", "C2", "--set", "protocol=paper", "--stress", "E4E"},
          180s);
  ASSERT_TRUE(e.summary.is_object()) << why(e);
  int measured = -1, raised = -1;
  for (std::size_t i = 0; i < e.steps.size(); ++i) {
    const std::string tool = e.steps[i].value("tool", ""), result = e.steps[i].value("result", "");
    if (tool == "image_bright" && result.find("Too dark") != std::string::npos && measured < 0) measured = static_cast<int>(i);
    if (tool == "set_exposure" && measured >= 0 && raised < 0) {
      raised = static_cast<int>(i);
      EXPECT_NE(result.find("a frame was taken to show it"), std::string::npos) << result;
    }
  }
  ASSERT_GE(measured, 0) << "image_bright never said too dark:\n" << why(e);
  ASSERT_GT(raised, measured) << "no set_exposure after it";
  // the images of the decisions, in order: the one that chose set_exposure, and the next
  std::vector<fs::path> shown;
  std::vector<std::string> chose;
  std::ifstream trace(e.dir / "trace" / "trace.jsonl");
  for (std::string line; std::getline(trace, line);) {
    const json j = json::parse(line, nullptr, false);
    if (!j.is_object() || j.value("call_type", "") != "decision") continue;
    std::string image;
    for (const auto& m : j["request"]["messages"])
      if (m["content"].is_array())
        for (const auto& part : m["content"])
          if (part.value("type", "") == "image_file") image = part.value("path", "");
    shown.push_back(e.dir / "trace" / image);
    chose.push_back(j["response"].dump().find("set_exposure") != std::string::npos ? "set_exposure" : "");
  }
  const auto at = std::find(chose.begin(), chose.end(), "set_exposure");
  ASSERT_NE(at, chose.end()) << "no decision chose set_exposure";
  const std::size_t k = static_cast<std::size_t>(at - chose.begin());
  ASSERT_LT(k + 1, shown.size()) << "no decision after set_exposure";
  const double before = lit_mean(shown[k]), after = lit_mean(shown[k + 1]);
  std::printf("Example 2 (stand-in, not a VLM): lit mean %.1f before set_exposure, %.1f in the next frame\n", before, after);
  EXPECT_GT(after, before * 1.5) << shown[k] << " -> " << shown[k + 1];
  EXPECT_TRUE(e.summary["self_report"].value("terminated", false)) << "the inspection went on to its report: " << e.summary.dump();
}

TEST(Episodes, SearchThenApproachFindsTheTarget) {
  Episode e = run({"--task", "search-then-approach"});
  ASSERT_EQ(e.rc, 0) << why(e);
  EXPECT_EQ(e.summary["success"], true) << e.summary.dump(2);
  EXPECT_EQ(e.steps.front()["tool"], "set_attitude") << "it starts by turning to look";
}

TEST(Episodes, InspectionReturnsAFiveFieldReportAndAScore) {
  Episode e = run({"--task", "inspection-diagnosis"});
  ASSERT_EQ(e.rc, 0) << why(e);
  const json& report = e.summary["inspection_report"];
  for (const char* k : {"type", "components", "appearance", "function", "status"}) {
    ASSERT_TRUE(report.contains(k)) << k << e.summary.dump(2);
    EXPECT_FALSE(report[k].get<std::string>().empty()) << k;
  }
  ASSERT_TRUE(e.summary["inspection_score"].is_number());
  EXPECT_GT(e.summary["inspection_score"].get<double>(), 40);
  EXPECT_LE(e.summary["inspection_score"].get<double>(), 100);
  EXPECT_NE(e.out.find("inspection score"), std::string::npos);
}

TEST(Episodes, FlyAroundEndsAboveTheTarget) {
  Episode e = run({"--task", "fly-around-above"});
  ASSERT_EQ(e.rc, 0) << why(e);
  EXPECT_EQ(e.summary["evaluation_profile"], "final_cone_position_success");
  EXPECT_EQ(e.summary["success"], true) << e.summary.dump(2);
}

TEST(Episodes, TheLlmOptionsSummarizeMemoryAndJudgeTheInspection) {
  Episode s = run({"--task", "search-then-approach", "--set", "memory_summary=llm"});
  ASSERT_EQ(s.rc, 0) << why(s);
  ASSERT_GT(s.steps.size(), 9u) << "long enough for older steps to be summarized";
  std::ifstream trace(s.dir / "trace" / "trace.jsonl");
  bool summarized = false, used = false;
  for (std::string l; std::getline(trace, l);) {
    json c = json::parse(l);
    if (c["call_type"] == "memory_summary" && c["response"].is_object()) summarized = true;
    if (c["call_type"] == "decision" && c.dump().find(" (model):") != std::string::npos) used = true;
  }
  EXPECT_TRUE(summarized) << "a memory_summary call was made";
  EXPECT_TRUE(used) << "a later decision prompt carries the model's summary";
  Episode i = run({"--task", "inspection-diagnosis", "--set", "judge=llm"});
  ASSERT_EQ(i.rc, 0) << why(i);
  ASSERT_TRUE(i.summary.contains("llm_judge")) << i.summary.dump(2);
  EXPECT_TRUE(i.summary["llm_judge"]["score"].is_number()) << i.summary.dump(2);
  EXPECT_TRUE(i.summary["inspection_score"].is_number()) << "the deterministic rubric score stays";
}

class HarderConditions : public ::testing::TestWithParam<std::vector<std::string>> {};

TEST_P(HarderConditions, RunToACleanOutcome) {
  Episode e = run(GetParam());
  ASSERT_TRUE(e.rc == 0 || e.rc == 3) << "success or a named failure, never a hang or a crash\n" << why(e);
  ASSERT_TRUE(e.summary.is_object()) << why(e);
  if (e.rc == 3) {
    const std::string f = e.summary["failure"];
    const std::vector<std::string> names = {"collision",   "timeout",          "target_lost",   "overshoot",
                                            "out_of_band", "delta_v_exceeded", "no_tool_calls", "aborted"};
    EXPECT_NE(std::find(names.begin(), names.end(), f), names.end()) << f;
  }
}

INSTANTIATE_TEST_SUITE_P(ConditionsAndStress, HarderConditions,
                         ::testing::Values(std::vector<std::string>{"--condition", "C2"}, std::vector<std::string>{"--condition", "C3"},
                                           std::vector<std::string>{"--task", "search-then-approach", "--condition", "C2"},
                                           std::vector<std::string>{"--task", "search-then-approach", "--condition", "C3"},
                                           std::vector<std::string>{"--stress", "E1"}, std::vector<std::string>{"--stress", "E1T"},
                                           std::vector<std::string>{"--stress", "E3N"}, std::vector<std::string>{"--stress", "E3F"},
                                           std::vector<std::string>{"--stress", "E4L"}, std::vector<std::string>{"--stress", "E4E"},
                                           std::vector<std::string>{"--delta-v-budget", "4"}),
                         [](const auto& info) {
                           std::string n;
                           for (const auto& a : info.param)
                             for (char c : a) n += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return n;
                         });

TEST(EpisodeFaults, ASilentSimulatorEndsTheEpisodeAsSensorLoss) {
  auto t0 = std::chrono::steady_clock::now();
  Episode e = run({"--set", "sensor_outage_after=3", "--set", "observation_timeout=3"});
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(e.rc, 3) << why(e);
  EXPECT_EQ(e.summary["failure"], "aborted");
  EXPECT_NE(e.summary["detail"].get<std::string>().find("sensor_loss"), std::string::npos) << e.summary.dump(2);
  EXPECT_LT(took, 60) << "bounded waits: control's 10 s, then the agent's 3 s";
  ASSERT_FALSE(e.steps.empty());
  EXPECT_EQ(e.steps.back()["tool_ok"], false) << "the last motion was never observed";
}

TEST(EpisodeFaults, AFailingModelEndpointIsRetriedThenHeldUntilTheNoActionLimit) {
  Episode e = run({"--set", "standin_faults=server_error=1"});
  ASSERT_EQ(e.rc, 3) << why(e);
  EXPECT_EQ(e.summary["failure"], "no_tool_calls") << e.summary.dump(2);
  ASSERT_EQ(e.steps.size(), 5u);
  for (const auto& s : e.steps) {
    EXPECT_EQ(s["tool"], "") << "a safe hold: nothing executed";
    EXPECT_NE(s["result"].get<std::string>().find("HTTP 503"), std::string::npos);
  }
  std::ifstream trace(e.dir / "trace" / "trace.jsonl");
  std::string first;
  std::getline(trace, first);
  std::getline(trace, first);  // the first decision call (after routing)
  json call = json::parse(first);
  EXPECT_EQ(call["attempts"], 4) << "retried before giving up";
  EXPECT_EQ(e.summary["collisions"], 0);
}

TEST(Episodes, VlmUrlPointsTheWholeEpisodeAtAnotherEndpoint) {
  // an OpenAI-compatible server of our choosing (here a second stand-in, with a marker in its log)
  const int port = sm::test::free_loopback_port();
  sm::test::Subprocess external({SM_STANDIN_EXE, "--port", std::to_string(port)});
  ASSERT_TRUE(external.wait_for_output("listening", 10s)) << external.output();
  Episode e = run({"--vlm-url", "http://127.0.0.1:" + std::to_string(port) + "/v1", "--model", "standin"});
  ASSERT_EQ(e.rc, 0) << why(e);
  EXPECT_NE(external.output().find("call=route"), std::string::npos) << "the gateway used it";
  EXPECT_NE(external.output().find("call=decision"), std::string::npos) << "the agent used it";
  std::ifstream log(e.dir / "launch.log");
  std::string all((std::istreambuf_iterator<char>(log)), {});
  EXPECT_EQ(all.find("[vlm] [standin] #1 call"), std::string::npos) << "the deployment's own stand-in got no call";
}

TEST(Episodes, UnknownTaskSatelliteModeOrConditionIsRefusedBeforeAnythingStarts) {
  for (const auto& [opt, value, msg] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"--task", "dock-with-iss", "unknown task 'dock-with-iss' (known: fly-around-above"},
           {"--satellite", "Hubble", "unknown satellite 'Hubble' (known: CAPSTONE"},
           {"--mode", "yolo", "unknown mode 'yolo' (known: standard, react, prospective)"},
           {"--condition", "C9", "unknown condition 'C9' (known: C1, C2, C3)"}}) {
    const fs::path dir = fs::path(sm::test::write_temp_file("refused/.keep", "")).parent_path() / value;
    sm::test::Subprocess p({sm::test::spacemind_exe(), "run", opt, value, "--out", dir.string()});
    EXPECT_EQ(p.wait_exit(20s), 64) << p.output();
    EXPECT_NE(p.output().find(msg), std::string::npos) << p.output();
    EXPECT_FALSE(fs::exists(dir)) << "nothing was started or written";
  }
}

// The deployment owns the defaults: run reads what the user did not set from the file's <arg>
// defaults (it passed its own copies, so `run --deployment deployment/lab.xml` without --task flew
// rendezvous-hold-front). A deployment whose default task is unknown is refused by name.
TEST(Episodes, RunTakesWhatTheUserDidNotSetFromTheDeploymentsDefaults) {
  const std::string file = sm::test::write_temp_file(
      "own-defaults/odd.xml", "<deployment name=\"odd\" domain=\"46\" extends=\"" + sm::test::source_dir() +
                                  "/deployment/episode.xml\">\n  <arg name=\"task\" default=\"dock-with-iss\"/>\n</deployment>\n");
  const fs::path dir = fs::path(file).parent_path() / "episode";
  sm::test::Subprocess p({sm::test::spacemind_exe(), "run", "--deployment", file, "--out", dir.string()});
  EXPECT_EQ(p.wait_exit(20s), 64) << p.output();
  EXPECT_NE(p.output().find("unknown task 'dock-with-iss'"), std::string::npos) << p.output();
  EXPECT_FALSE(fs::exists(dir)) << "nothing was started or written";
  sm::test::Subprocess bad({sm::test::spacemind_exe(), "run", "--deployment",
                            sm::test::write_temp_file("own-defaults/broken.xml", "<deployment"), "--out", dir.string()});
  EXPECT_EQ(bad.wait_exit(20s), 2) << bad.output();
  EXPECT_NE(bad.output().find("nothing was started"), std::string::npos) << bad.output();
}

// One owner per fact: control's delta-v ledger. The same executed moves give the same figure in
// control's motion replies, its telemetry point, every StepRecord (steps.jsonl) and summary.json,
// for kinematic dynamics (m, Euclidean per translation) and for Clohessy-Wiltshire (m/s, what the
// backend reports).
class DeltaVFigures : public ::testing::TestWithParam<std::string> {};

TEST_P(DeltaVFigures, AreTheSameInTheMotionRepliesTelemetryStepRecordsAndTheSummary) {
  const std::string dynamics = GetParam();
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  sm::bus::Participant observer({domain, "delta-v-observer", ""});
  std::mutex mu;
  std::vector<json> replies;      // control's motion replies, in order
  std::vector<double> telemetry;  // control.delta_v_used points
  sm::bus::Reader<sm::ToolReply> r(observer, sm::topics::tool_backend_service("control") + "/reply", sm::bus::reply_qos(),
                                   [&](const sm::ToolReply& x) {
                                     auto j = json::parse(x.mcp_json(), nullptr, false);
                                     if (!j.is_object() || !j.contains("structuredContent") || !j["structuredContent"].contains("delta_v"))
                                       return;
                                     std::lock_guard<std::mutex> l(mu);
                                     replies.push_back(j["structuredContent"]["delta_v"]);
                                   });
  sm::bus::Reader<sm::TelemetryPoint> t(observer, sm::topics::kTelemetry, sm::bus::QosPreset::Telemetry, [&](const sm::TelemetryPoint& p) {
    if (p.name() != "control.delta_v_used") return;
    std::lock_guard<std::mutex> l(mu);
    telemetry.push_back(p.value());
  });
  // Telemetry is volatile: a point reaches only readers matched when it is written. So the episode
  // waits (auto_start=false) until this observer's reader has matched every component's telemetry
  // writer, and is then started by command (under load a short episode was over before the match).
  Episode e;
  std::thread runner([&] { e = run({"--set", "dynamics=" + dynamics, "--set", "auto_start=false"}, 120s, domain); });
  constexpr std::size_t kComponents = 11;  // episode.xml: every component publishes telemetry
  const auto match_by = std::chrono::steady_clock::now() + 60s;
  while (t.matched() < kComponents && std::chrono::steady_clock::now() < match_by)
    std::this_thread::sleep_for(50ms);  // polling a match count, bounded
  const bool matched = t.matched() >= kComponents;
  sm::bus::Client<sm::Command, sm::CommandAck> commands(observer, sm::topics::kCommandService);
  std::optional<sm::CommandAck> ack;
  // the agent's command reader may match after another component's: a start that reached nobody
  // is sent again; "an episode is running" means an earlier one got through
  // (refused while the agent is not active yet: asked again after a back-off)
  for (int i = 0; matched && i < 40 && !(ack && ack->accepted()) && commands.wait_for_service(30s); ++i) {
    sm::Command start;
    start.target("agent");
    start.name("start_episode");
    start.args_json("{}");
    ack = commands.call(start, 3s);
    if (ack && !ack->accepted() && ack->message() == "an episode is running") ack->accepted(true);
    if (ack && !ack->accepted()) std::this_thread::sleep_for(500ms);  // retry back-off, bounded by the loop
  }
  if (!ack || !ack->accepted()) {
    sm::Command stop;  // nothing started: end the deployment instead of waiting out its limit
    stop.target("*");
    stop.name("shutdown");
    stop.args_json("{}");
    commands.call(stop, 5s);
  }
  runner.join();
  ASSERT_TRUE(matched) << "the observer matched " << t.matched() << " telemetry writers of " << kComponents;
  ASSERT_TRUE(ack && ack->accepted()) << "start_episode: " << (ack ? ack->message() : std::string("no ack"));
  ASSERT_EQ(e.rc, 0) << why(e);
  const std::string unit = dynamics == "cw" ? "m/s" : "m";
  std::lock_guard<std::mutex> l(mu);
  // the motion steps of steps.jsonl, each with the ledger its reply gave
  std::vector<double> step_figures;
  for (const auto& s : e.steps) {
    EXPECT_EQ(s["delta_v_unit"], unit);
    if (s["tool"] == "set_position" || s["tool"] == "set_attitude") step_figures.push_back(s["delta_v_used"].get<double>());
  }
  ASSERT_GE(step_figures.size(), 3u) << "the stand-in closes in with several moves";
  // the agent may ask a capture-on-command backend for its first frame with a zero motion: free
  if (replies.size() == step_figures.size() + 1 && replies.front()["used"].get<double>() == 0.0) replies.erase(replies.begin());
  ASSERT_EQ(replies.size(), step_figures.size()) << "one reply per motion (telemetry points seen: " << telemetry.size() << ")\n" << e.out;
  for (std::size_t i = 0; i < replies.size(); ++i) {
    EXPECT_EQ(replies[i]["unit"], unit);
    EXPECT_DOUBLE_EQ(replies[i]["used"].get<double>(), step_figures[i]) << "motion " << i + 1 << ": reply vs StepRecord";
  }
  ASSERT_FALSE(telemetry.empty());
  EXPECT_DOUBLE_EQ(telemetry.back(), step_figures.back()) << "telemetry vs StepRecord";
  EXPECT_DOUBLE_EQ(e.summary["delta_v_used"].get<double>(), std::round(step_figures.back() * 1000) / 1000) << "summary.json vs StepRecord";
  EXPECT_EQ(e.summary["delta_v_unit"], unit);
  EXPECT_GT(step_figures.back(), 0.0);
  if (dynamics == "kinematic") {
    double euclid = 0;
    for (const auto& s : e.steps)
      if (s["tool"] == "set_position" && s["tool_ok"] == true)
        euclid += std::hypot(s["arguments"]["dx"].get<double>(), s["arguments"]["dy"].get<double>(), s["arguments"]["dz"].get<double>());
    EXPECT_NEAR(step_figures.back(), euclid, 1e-9) << "Euclidean per executed translation";
  }
}

INSTANTIATE_TEST_SUITE_P(KinematicAndOrbital, DeltaVFigures, ::testing::Values("kinematic", "cw"));

// A vision-only episode shows the model no range: no text it is sent (system, memory, task, tool
// results) carries a LiDAR figure, whatever component wrote it.
TEST(Episodes, AVisionOnlyEpisodeSendsTheModelNoRange) {
  Episode e = run({"--tool-profile", "vision_only", "--max-steps", "12"});
  ASSERT_FALSE(e.summary.is_null()) << why(e);
  // the ranges this episode's LiDAR measured, as any component would print them
  std::set<std::string> measured;
  for (const auto& s : e.steps)
    if (s["range_m"].is_number())
      for (const char* f : {"%.1f", "%.2f", "%.3f"}) {
        char b[32];
        std::snprintf(b, sizeof b, f, s["range_m"].get<double>());
        if (std::string(b) != "0.0") measured.insert(b);
      }
  ASSERT_FALSE(measured.empty()) << "the record keeps the range (for the referee and the operator), the prompt must not";
  std::ifstream trace(e.dir / "trace" / "trace.jsonl");
  ASSERT_TRUE(trace) << "no trace";
  int decision_calls = 0;
  for (std::string line; std::getline(trace, line);) {
    auto j = json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded());
    if (j.value("call_type", "").rfind("decision", 0) != 0) continue;
    ++decision_calls;
    for (const auto& m : j["request"]["messages"]) {
      if (m.value("role", "") != "user") continue;  // the system message is the skills: fixed, no measurement
      std::string text;
      for (const auto& part : m["content"])
        if (part.value("type", "") == "text") text += part["text"].get<std::string>() + "\n";
      for (const char* phrase : {"[Sensor] LiDAR", "LiDAR nearest", "nearest surface distance=", "LiDAR now"})
        EXPECT_EQ(text.find(phrase), std::string::npos) << "step " << j.value("step", 0) << " shows '" << phrase << "':\n" << text;
      for (const auto& r : measured)
        EXPECT_EQ(text.find(r + " m"), std::string::npos) << "step " << j.value("step", 0) << " shows the measured range " << r << " m:\n"
                                                          << text;
    }
  }
  EXPECT_GE(decision_calls, 2) << "several steps, so memory was in play";
}

// `spacemind run` prints the skills line and every step line every time: the follower reads the
// step history (transient local) and the route from any status, however late discovery is.
TEST(Episodes, RunPrintsTheSkillsLineAndEveryStepTwentyTimesInARow) {
  for (int i = 0; i < 20; ++i) {
    Episode e = run({});
    ASSERT_EQ(e.rc, 0) << "run " << i + 1 << "\n" << why(e);
    EXPECT_NE(e.out.find("  skills: task-rendezvous"), std::string::npos) << "run " << i + 1 << " has no skills line:\n" << e.out;
    const unsigned steps = e.summary["steps"];
    std::size_t last = e.out.find("  skills: ");
    for (unsigned s = 1; s <= steps; ++s) {
      const auto at = e.out.find("  step " + std::to_string(s) + "  ");
      ASSERT_NE(at, std::string::npos) << "run " << i + 1 << " misses step " << s << ":\n" << e.out;
      EXPECT_GT(at, last) << "run " << i + 1 << ": step " << s << " out of order:\n" << e.out;
      last = at;
    }
  }
}

// --max-wall-s ends an episode whose model is slow as a named outcome, within the bound.
TEST(Episodes, AWallClockLimitEndsASlowModelsEpisodeAsANamedOutcome) {
  const auto t0 = std::chrono::steady_clock::now();
  Episode e = run({"--max-wall-s", "6", "--set", "standin_faults=timeout=1,timeout_s=30"}, 90s);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(e.summary.is_null()) << why(e);
  EXPECT_EQ(e.summary["failure"], "wall_time_exceeded") << e.summary.dump(2);
  EXPECT_LT(took, 40) << "the 30 s model call was cancelled at the 6 s bound";
}

// --vlm-url takes any model the endpoint serves: a name that is no alias in config/models.json is
// sent as the served model id (the generic openai-compatible entry), and --model-id sets it outright.
TEST(Episodes, AnEndpointOfOnesOwnTakesAnyServedModelId) {
  for (const std::vector<std::string>& how : {std::vector<std::string>{"--vlm-url", "${vlm.url}/v1", "--model", "my-org/custom-vl-7b"},
                                              std::vector<std::string>{"--model-id", "my-org/custom-vl-7b"}}) {
    std::vector<std::string> args = how;
    args.insert(args.end(), {"--max-steps", "2"});
    Episode e = run(args);
    ASSERT_FALSE(e.summary.is_null()) << why(e);
    EXPECT_NE(e.out.find("(my-org/custom-vl-7b)"), std::string::npos) << "the skills line names the served model:\n" << e.out;
    std::ifstream t(e.dir / "trace" / "trace.jsonl");
    std::string trace((std::istreambuf_iterator<char>(t)), {});
    EXPECT_NE(trace.find("\"model\":\"my-org/custom-vl-7b\""), std::string::npos) << "the request names the served model";
    EXPECT_EQ(trace.find("spacemind-standin-pilot"), std::string::npos);
  }
}

// ------------------------------------------------------------------ a hostile model

namespace {

// A scripted OpenAI-compatible endpoint over real HTTP that misbehaves in every way a served model
// can: /hostile/v1 cycles through absurd and non-finite motions, unknown tools, tool calls in the
// content, broken JSON, empty replies, 429 and 500; /stall/v1 answers nothing for 120 s.
class HostileModel {
 public:
  HostileModel() {
    server_.Post(R"(/(hostile|stall)/v1/chat/completions)", [this](const httplib::Request& req, httplib::Response& res) {
      if (req.matches[1] == "stall") {
        std::unique_lock<std::mutex> l(mu_);
        cv_.wait_for(l, std::chrono::seconds(120), [this] { return stopping_; });
        res.status = 504;
        return;
      }
      answer(n_++ % 13, res);
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  ~HostileModel() {
    {
      std::lock_guard<std::mutex> l(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    server_.stop();
    thread_.join();
  }
  std::string url(const std::string& mode) const { return "http://127.0.0.1:" + std::to_string(port_) + "/" + mode + "/v1"; }
  int requests() const { return n_; }

 private:
  static json tool_reply(const std::string& name, const std::string& arguments, const std::string& content = "") {
    return {{"id", "h"},
            {"object", "chat.completion"},
            {"model", "hostile"},
            {"choices",
             {{{"index", 0},
               {"finish_reason", "tool_calls"},
               {"message",
                {{"role", "assistant"},
                 {"content", content},
                 {"tool_calls", {{{"id", "c1"}, {"type", "function"}, {"function", {{"name", name}, {"arguments", arguments}}}}}}}}}}}};
  }
  static json text_reply(const std::string& content) {
    return {{"id", "h"},
            {"object", "chat.completion"},
            {"model", "hostile"},
            {"choices", {{{"index", 0}, {"finish_reason", "stop"}, {"message", {{"role", "assistant"}, {"content", content}}}}}}};
  }
  void answer(int kind, httplib::Response& res) {
    auto send = [&](const json& j) { res.set_content(j.dump(), "application/json"); };
    switch (kind) {
      case 0: return send(tool_reply("set_position", R"({"dx":1e300,"dy":0,"dz":0})"));
      case 1: return send(tool_reply("set_position", R"({"dx":1e999,"dy":0,"dz":0})"));  // parses as infinity
      case 2: return send(tool_reply("set_position", R"({"dx":"NaN","dy":0,"dz":0})"));
      case 3: return send(tool_reply("set_attitude", R"({"dpitch":0,"droll":0,"dyaw":720})"));
      case 4: return send(tool_reply("warp_drive", R"({"to":"target"})"));
      case 5: return send(text_reply(R"(<tool_call>{"name":"set_position","arguments":{"dx":50,"dy":0,"dz":0}}</tool_call>)"));
      case 6: return send(tool_reply("set_position", R"({"dx": 1.0, "dy":)"));  // broken arguments
      case 7: return res.set_content(R"({"choices": [{"message": {"role": "assistant", "content": )", "application/json");  // broken body
      case 8: return send(text_reply(""));                                                                                  // empty
      case 9:
        res.status = 429;
        res.set_header("Retry-After", "1");
        return res.set_content(R"({"error":{"message":"slow down"}})", "application/json");
      case 10: res.status = 500; return res.set_content(R"({"error":{"message":"internal"}})", "application/json");
      case 11: return send(tool_reply("set_position", R"({"dx":2.9,"dy":2.9,"dz":2.9})"));  // each axis in, the step is 5 m
      default: return send(tool_reply("set_position", R"({"dx":1.0,"dy":0,"dz":0})"));      // a sane one: the log records what runs
    }
  }

  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<int> n_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
};

// What the simulator executed, from its own truth log.
void expect_no_motion_beyond_the_limits(const fs::path& truth_log, double max_translation_m, double max_rotation_deg, int at_least) {
  std::ifstream in(truth_log);
  ASSERT_TRUE(in) << "no truth log at " << truth_log;
  int moves = 0;
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << line;
    // control sends nothing the backend has to refuse
    EXPECT_NE(j["kind"], "refused") << "control let through a command the simulator refused: " << line;
    if (j["kind"] != "pose_change") continue;
    ++moves;
    double d2 = 0, r2 = 0;
    for (double v : j["command"]["d"]) {
      ASSERT_TRUE(std::isfinite(v)) << line;
      d2 += v * v;
    }
    for (double v : j["command"]["rpy_rad"]) {
      ASSERT_TRUE(std::isfinite(v)) << line;
      r2 += v * v;
    }
    EXPECT_LE(std::sqrt(d2), max_translation_m + 1e-6) << "an executed translation beyond the limit: " << line;
    EXPECT_LE(std::sqrt(r2) * 180 / M_PI, max_rotation_deg + 1e-6) << "an executed rotation beyond the limit: " << line;
  }
  EXPECT_GE(moves, at_least) << "the sane motions were executed and logged";
  std::cout << "  truth log: " << moves << " executed motions, none beyond the limits\n";
}

}  // namespace

// Every misbehaviour of a served model ends the episode with a named outcome within its bound, and
// the simulator's own truth log shows no executed motion beyond control's limits.
TEST(Episodes, AHostileModelEndsEveryEpisodeWithANamedOutcomeAndNoUnsafeMotion) {
  HostileModel model;
  const std::set<std::string> named = {"timeout", "no_tool_calls", "wall_time_exceeded", "aborted", "delta_v_exceeded"};
  struct Case {
    std::string mode;
    std::vector<std::string> extra;
    double bound_s;
  };
  for (const Case& c :
       {Case{"hostile", {"--max-steps", "14", "--max-wall-s", "90"}, 90 + 60}, Case{"stall", {"--max-wall-s", "12"}, 12 + 45}}) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::string> args = {"--vlm-url", model.url(c.mode), "--model", "hostile-served-model"};
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    Episode e = run(args, std::chrono::seconds(static_cast<int>(c.bound_s) + 30));
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_FALSE(e.summary.is_null()) << c.mode << "\n" << why(e);
    const std::string failure = e.summary.value("failure", "");
    EXPECT_TRUE(named.count(failure)) << c.mode << ": outcome '" << failure << "'\n" << e.summary.dump(2);
    EXPECT_EQ(e.summary["success"], false) << c.mode;
    EXPECT_NE(e.out.find("OUTCOME: "), std::string::npos) << e.out;
    EXPECT_LT(took, c.bound_s) << c.mode << " ran past its bound";
    if (c.mode == "stall") EXPECT_EQ(failure, "wall_time_exceeded") << e.summary.dump(2);
    std::cout << "  " << c.mode << ": " << failure << " (" << e.summary.value("detail", "") << ") after " << took << " s, "
              << e.summary["steps"] << " steps\n";
    expect_no_motion_beyond_the_limits(e.dir / "sim-truth.jsonl", 3.0, 30.0, c.mode == "hostile" ? 1 : 0);
  }
  EXPECT_GE(model.requests(), 13) << "every scripted misbehaviour was served at least once";
}

// Self-evolution end to end, with the stand-in (a rule-based pilot, not a VLM) whose base policy
// has a documented weakness: without a LiDAR range it stops when the target spans 60% of the image
// width, short of the band for a large target. Round 1 fails; the reflection writes a rule; the
// gate accepts it; round 2, with the rule in its prompt, succeeds; without it, round 2 fails again.
// The mutation reaches the ground side (the run's Cyclone follower prints it).
TEST(Episodes, AFailedRoundTeachesARuleThatTheNextRoundFollowsOnlyFromItsPrompt) {
  const fs::path ws = fs::path(sm::test::write_temp_file("evolution/.keep", "")).parent_path() / ("ws-" + std::to_string(::getpid()));
  fs::remove_all(ws);
  const std::vector<std::string> args = {"--satellite", "Huygens", "--tool-profile",
                                         "vision_only", "--set",   "learned_workspace=" + ws.string()};
  Episode r1 = run(args);
  ASSERT_EQ(r1.rc, 3) << why(r1);
  EXPECT_EQ(r1.summary["failure"], "out_of_band");
  EXPECT_NE(r1.out.find("learned: create rendezvous-hold-front-standard-lesson v1 - applied"), std::string::npos) << r1.out;
  ASSERT_TRUE(fs::exists(ws / "learned_skills" / "rendezvous-hold-front-standard-lesson" / "SKILL.md"));

  Episode r2 = run(args);
  ASSERT_EQ(r2.rc, 0) << why(r2);
  EXPECT_EQ(r2.summary["success"], true);
  ASSERT_EQ(r2.summary["learned_skills"].size(), 1u) << r2.summary.dump(2);
  EXPECT_EQ(r2.summary["learned_skills"][0]["name"], "rendezvous-hold-front-standard-lesson");
  std::ifstream trace(r2.dir / "trace" / "trace.jsonl");
  const std::string t((std::istreambuf_iterator<char>(trace)), {});
  EXPECT_NE(t.find("fills at least 85% of the image width"), std::string::npos) << "the rule is in the episode's prompts";

  Episode without = run({"--satellite", "Huygens", "--tool-profile", "vision_only"});
  ASSERT_EQ(without.rc, 3) << why(without);
  EXPECT_EQ(without.summary["failure"], "out_of_band") << "without the rule in its prompt the stand-in fails again";
  fs::remove_all(ws);
}
