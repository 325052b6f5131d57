// The stand-in model server (sm-vlm-standin) over real HTTP: it answers every call type SpaceMind
// makes with output the client and parsers accept, its faults exercise the recovery paths, and its
// decisions fly a simulator episode to the hold point.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <regex>

#include "pilot.hpp"
#include "spacemind/agent/prompt.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/sim/model.hpp"
#include "spacemind/sim/simulator.hpp"
#include "spacemind/skill_gateway/router.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/vlm/client.hpp"
#include "spacemind/vlm/json_text.hpp"
#include "test_support.hpp"

#include <atomic>
#include <thread>

// After Eigen (via the simulator headers): httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen.
#include <httplib.h>

using namespace std::chrono_literals;
using nlohmann::json;
using namespace sm::vlm;

namespace {

// Starts the stand-in on a free port with extra options; the port is read from its banner.
class Standin {
 public:
  explicit Standin(std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {SM_STANDIN_EXE, "--port", "0"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    proc_ = std::make_unique<sm::test::Subprocess>(argv);
    EXPECT_TRUE(proc_->wait_for_output("/v1\n", 10s)) << proc_->output();
    std::smatch m;
    std::string out = proc_->output();
    if (std::regex_search(out, m, std::regex(R"(listening on http://127\.0\.0\.1:([0-9]+)/v1)"))) port_ = std::stoi(m[1]);
    EXPECT_GT(port_, 0) << out;
  }
  ~Standin() {
    proc_->signal(SIGTERM);
    proc_->wait_exit(5s);
  }
  ModelConfig config() const {
    ModelConfig c = load_model_config(default_models_file(), "standin");
    c.base_url = "http://127.0.0.1:" + std::to_string(port_) + "/v1";
    return c;
  }
  std::string output() const { return proc_->output(); }

 private:
  std::unique_ptr<sm::test::Subprocess> proc_;
  int port_ = 0;
};

json nav_mcp_tools() {
  json num = {{"type", "number"}};
  auto obj = [](json props, std::vector<std::string> req) {
    return json{{"type", "object"}, {"properties", props}, {"required", req}, {"additionalProperties", false}};
  };
  return json::array({
      {{"name", "set_position"},
       {"description", "translate, body frame, m"},
       {"inputSchema", obj({{"dx", num}, {"dy", num}, {"dz", num}}, {"dx", "dy", "dz"})}},
      {{"name", "set_attitude"},
       {"description", "rotate, degrees"},
       {"inputSchema", obj({{"dpitch", num}, {"droll", num}, {"dyaw", num}}, {"dpitch", "droll", "dyaw"})}},
      {{"name", "terminate_navigation"}, {"description", "stop"}, {"inputSchema", obj({{"reason", {{"type", "string"}}}}, {"reason"})}},
      {{"name", "knowledge_base"}, {"description", "mission knowledge"}, {"inputSchema", obj(json::object(), {})}},
  });
}

struct Frame {
  std::string png;
  sm::lidar::Summary lidar;
  sm::contract::PoseTruth truth;
};

Frame frame_of(sm::sim::Simulator& sim, std::uint64_t stamp) {
  auto cap = sim.capture(stamp);
  Frame f;
  auto png = sm::codec::encode_png(cap.rgb.pixels.data(), cap.rgb.width, cap.rgb.height, cap.rgb.channels);
  f.png.assign(png.begin(), png.end());
  f.lidar = sm::lidar::summarize(cap.lidar.xyz);
  f.truth = cap.pose_truth;
  return f;
}

std::unique_ptr<sm::sim::Simulator> make_sim(const std::string& satellite, const std::string& task, const std::string& condition) {
  static auto models = sm::sim::load_satellites(sm::sim::default_satellites_file());
  sm::sim::SimConfig cfg;
  cfg.satellite = satellite;
  sm::sim::apply_preset(cfg, task, condition, {});
  return std::make_unique<sm::sim::Simulator>(*sm::sim::find_model(models, satellite), cfg);
}

struct Skills {
  std::vector<sm::skills::Skill> catalogue = sm::skills::load_catalogue({sm::test::source_dir() + "/skills"});
  sm::tools::ToolProfiles profiles = sm::tools::ToolProfiles::load(sm::tools::default_tool_profiles_file(), {});
  sm::skills::Manifest manifest = sm::skills::load_manifest(sm::skills::default_manifest_file(), catalogue, profiles.names());
};
Skills& skills() {
  static Skills s;
  return s;
}

ChatRequest decision_request(const std::string& task, const std::string& mode, const Frame& f) {
  auto& s = skills();
  sm::skills::Router router(s.manifest, s.catalogue);
  sm::skills::RouteInput in{task, s.manifest.tasks.at(task).user_task, mode, "hybrid_nav", {}};
  auto route = router.fallback(in, "test");
  auto ep = sm::agent::episode_prompt(s.manifest, s.catalogue, mode, "main", route.selected(), {}, nav_mcp_tools());
  sm::agent::StepContext step;
  step.user_task = s.manifest.tasks.at(task).user_task;
  step.lidar_text = true;
  step.lidar = f.lidar;
  ChatRequest r;
  r.call_type = mode == "react" ? "react" : "decision";
  r.system = ep.system;
  r.text = {sm::agent::task_text(step)};
  r.images = {{f.png, ""}};
  r.tools = ep.tools;
  return r;
}

// A JSON-mode call (the schema named, any object) and the object its reply holds; null (and a test
// failure) when the call fails or the reply holds none.
json json_reply(Client& client, ChatRequest r, const std::string& schema) {
  r.schema_name = schema;
  r.response_schema = {{"type", "object"}};
  ChatResponse resp = client.chat(r);
  EXPECT_TRUE(resp.ok) << resp.error;
  auto j = extract_json_object(resp.content);
  EXPECT_TRUE(j) << resp.content;
  return j.value_or(json());
}

}  // namespace

TEST(Standin, ListsItselfAsAStandInNotAVlm) {
  Standin s;
  ModelConfig c = s.config();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(c.base_url, m, std::regex(R"(:([0-9]+)/v1)")));
  httplib::Client http("127.0.0.1", std::stoi(m[1]));
  auto res = http.Get("/v1/models");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  json j = json::parse(res->body);
  EXPECT_EQ(j["data"][0]["id"], "spacemind-standin-pilot");
  EXPECT_NE(j["data"][0]["owned_by"].get<std::string>().find("not a VLM"), std::string::npos);
}

TEST(Standin, DecisionsAreValidToolCallsTowardTheTarget) {
  Standin s;
  Client client(s.config());
  auto sim = make_sim("CAPSTONE", "rendezvous-hold-front", "C1");
  Frame f = frame_of(*sim, 1);
  ChatResponse r = client.decide(decision_request("rendezvous-hold-front", "standard", f));
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.tool_calls.size(), 1u);
  EXPECT_EQ(r.tool_calls[0].problem, "");
  EXPECT_FALSE(r.tool_calls_from_content);
  // 11 m out, centred: it translates forward
  EXPECT_EQ(r.tool_calls[0].name, "set_position") << r.content;
  EXPECT_GT(r.tool_calls[0].arguments["dx"].get<double>(), 0.5);
  EXPECT_LE(r.tool_calls[0].arguments["dx"].get<double>(), 3.0);
  EXPECT_FALSE(r.content.empty()) << "it states its reasoning";
}

TEST(Standin, ReactRoundsCarryAThought) {
  Standin s;
  Client client(s.config());
  auto sim = make_sim("CAPSTONE", "search-then-approach", "C1");  // target off to one side
  Frame f = frame_of(*sim, 1);
  ChatResponse r = client.decide(decision_request("search-then-approach", "react", f));
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.content.rfind("Thought: ", 0), 0u) << r.content;
  ASSERT_EQ(r.tool_calls.size(), 1u);
  EXPECT_EQ(r.tool_calls[0].name, "set_attitude") << r.content;
  EXPECT_EQ(r.tool_calls[0].problem, "");
}

TEST(Standin, ProspectivePlansHaveThreeCandidatesAndSelectionsPickOne) {
  Standin s;
  Client client(s.config());
  auto sim = make_sim("CAPSTONE", "rendezvous-hold-front", "C1");
  Frame f = frame_of(*sim, 1);
  ChatRequest plan = decision_request("rendezvous-hold-front", "standard", f);
  plan.call_type = "plan";
  plan.tools = nullptr;
  const json j = json_reply(client, plan, "prospective_plan");
  ASSERT_EQ(j["candidates"].size(), 3u);
  for (const auto& c : j["candidates"]) {
    EXPECT_TRUE(c["action"].is_string());
    EXPECT_TRUE(c["args"].is_object());
    EXPECT_TRUE(c["predicted_outcome"].is_string());
    EXPECT_TRUE(c["risk"] == "low" || c["risk"] == "medium" || c["risk"] == "high");
  }
  ChatRequest sel;
  sel.call_type = "select";
  sel.system = "Evaluate the candidates and select one.";
  sel.text = {"Candidates:\n" + j.dump(2) + "\nSelect the best candidate. Output JSON only."};
  const json pick = json_reply(client, sel, "prospective_selection");
  EXPECT_EQ(pick["selected"], 0);
  EXPECT_EQ(pick["action"], j["candidates"][0]["action"]);
}

TEST(Standin, RoutesEveryTaskToItsOwnTaskSkillWithoutFallback) {
  Standin s;
  Client client(s.config());
  auto& sk = skills();
  sm::skills::Router router(sk.manifest, sk.catalogue);
  const std::map<std::string, std::string> expect = {
      {"rendezvous-hold-front", "task-rendezvous"},  {"search-then-approach", "task-search-approach"},
      {"inspection-diagnosis", "task-inspection"},   {"fly-around-above", "task-fly-around"},
      {"lab-rendezvous", "lab-task-approach-front"}, {"lab-search", "lab-task-search-approach"},
      {"lab-inspection", "lab-task-inspection"}};
  for (const auto& [task, primary] : expect) {
    const std::string profile = sk.manifest.tasks.at(task).default_tool_profile;
    sm::skills::RouteInput in{task, sk.manifest.tasks.at(task).user_task, "standard", profile, sk.profiles.find(profile)->allowed_tools};
    ChatRequest r;
    r.call_type = "skill_route";
    r.system = router.system_prompt();
    r.text = {router.user_message(in).dump(2)};
    r.schema_name = "skill_route";
    r.response_schema = router.reply_schema();
    ChatResponse resp = client.chat(r);
    ASSERT_TRUE(resp.ok) << resp.error << "\nthe stand-in said:\n" << s.output();
    auto d = router.decide(in, resp.content);
    EXPECT_FALSE(d.fallback_used) << task << ": " << d.reason;
    EXPECT_EQ(d.primary, primary) << task;
    for (const auto& h : d.helpers) EXPECT_NE(h, "compute-strategy") << "execute_code is not visible in hybrid_nav";
    if (task.rfind("lab-", 0) == 0) {  // the lab's own gateway, and the declared skill set
      auto declared = sk.manifest.tasks.at(task).fallback_skills;
      auto chosen = d.selected();
      std::sort(declared.begin(), declared.end()), std::sort(chosen.begin(), chosen.end());
      EXPECT_EQ(chosen, declared) << task;
    }
  }
}

TEST(Standin, ReflectionsReportsAndScoresAreWellFormed) {
  Standin s;
  Client client(s.config());
  auto text_call = [&](const std::string& schema, const std::string& system, const std::string& user) {
    ChatRequest r;
    r.call_type = schema;
    r.system = system;
    r.text = {user};
    const json j = json_reply(client, r, schema);
    return j.is_null() ? json::object() : j;
  };
  json failed = text_call("skill_mutation", "You are the experience reflector.",
                          "Episode summary:\n" + json({{"episode_id", "e1"},
                                                       {"task", "rendezvous-hold-front"},
                                                       {"run_mode", "standard"},
                                                       {"success", false},
                                                       {"failure_mode", "timeout"}})
                                                     .dump(2));
  EXPECT_EQ(failed["decision_type"], "create");
  for (const char* k : {"target_skill", "trigger_condition", "rule", "constraints"})
    EXPECT_FALSE(failed[k].get<std::string>().empty()) << k;
  json ok = text_call("skill_mutation", "You are the experience reflector.", "Episode summary:\n" + json({{"success", true}}).dump());
  EXPECT_EQ(ok["decision_type"], "no_change");
  auto sim = make_sim("CAPSTONE", "inspection-diagnosis", "C1");
  Frame f = frame_of(*sim, 1);
  ChatRequest rep;
  rep.call_type = "inspection_report";
  rep.system = "Write the inspection report.";
  rep.text = {
      "CAPSTONE: CubeSat. Mission: lunar orbit pathfinder. Maximum diameter 1.2 m. Known components: solar panels (2); antenna (1).\nWrite "
      "the inspection report as JSON."};
  rep.images = {{f.png, ""}};
  rep.schema_name = "inspection_report";
  rep.response_schema = {{"type", "object"}};
  ChatResponse rr = client.chat(rep);
  ASSERT_TRUE(rr.ok) << rr.error;
  auto report = extract_json_object(rr.content);
  ASSERT_TRUE(report) << rr.content;
  for (const char* k : {"type", "components", "appearance", "function", "status"})
    EXPECT_FALSE((*report)[k].get<std::string>().empty()) << k;
  EXPECT_NE((*report)["components"].get<std::string>().find("solar panels"), std::string::npos);
  json labels = {{"type", "CubeSat"},
                 {"function", "lunar orbit pathfinder"},
                 {"status", "intact"},
                 {"key_components", {"solar panels", "antenna"}},
                 {"visual_appearance", "gold body"}};
  json score = text_call("inspection_score", "You are a strict evaluator.",
                         "Labels:\n" + labels.dump(2) +
                             "\nDiagnosis: Type: CubeSat. Components: solar panels (2); antenna (1). Appearance: gold body. Function: "
                             "lunar orbit pathfinder. Status: intact.");
  ASSERT_TRUE(score["score"].is_number());
  EXPECT_GT(score["score"].get<double>(), 50);
  EXPECT_LE(score["score"].get<double>(), 100);
  for (const char* k : {"type", "components", "appearance", "function", "status"}) EXPECT_TRUE(score["breakdown"][k].is_number()) << k;
}

TEST(Standin, FaultsExerciseTheClientsRecoveryPaths) {
  auto sim = make_sim("CAPSTONE", "rendezvous-hold-front", "C1");
  Frame f = frame_of(*sim, 1);
  ChatRequest req = decision_request("rendezvous-hold-front", "standard", f);
  {
    Standin s({"--content-tool-call-rate", "1"});
    Client client(s.config());
    ChatResponse r = client.decide(req);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(r.tool_calls_from_content);
    EXPECT_EQ(r.tool_calls[0].name, "set_position");
    EXPECT_EQ(r.tool_calls[0].problem, "");
  }
  {
    Standin s({"--wrong-tool-rate", "1"});
    Client client(s.config());
    ChatResponse r = client.decide(req);
    EXPECT_FALSE(r.ok);
    EXPECT_TRUE(r.repaired);
    EXPECT_NE(r.error.find("unknown tool 'move_forward'"), std::string::npos) << r.error;
  }
  {
    Standin s({"--malformed-rate", "1"});
    Client client(s.config());
    ChatResponse r = client.decide(req);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("not a JSON object"), std::string::npos) << r.error;
  }
  {
    Standin s({"--rate-limit-rate", "0.5", "--server-error-rate", "0.2", "--seed", "7"});
    Client client(s.config());
    std::vector<double> waits;
    client.sleeper = [&](double w) { waits.push_back(w); };
    int retried = 0;
    for (int i = 0; i < 8; ++i) {
      ChatResponse r = client.decide(req);
      ASSERT_TRUE(r.ok) << i << ": " << r.error;
      retried += r.attempts > 1;
    }
    EXPECT_GT(retried, 0) << "seed 7 draws some faults";
    EXPECT_NE(std::find(waits.begin(), waits.end(), 1.0), waits.end()) << "Retry-After: 1 honoured";
    EXPECT_NE(s.output().find("fault=429"), std::string::npos);
  }
  {
    Standin s({"--timeout-rate", "1", "--timeout-s", "5"});
    ModelConfig c = s.config();
    c.timeout_s = 0.3;
    c.max_attempts = 2;
    Client client(c);
    client.sleeper = [](double) {};
    ChatResponse r = client.decide(req);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.attempts, 2);
    EXPECT_NE(r.error.find("Timeout"), std::string::npos) << r.error;
  }
}

// The smoke test: the stand-in's decisions, applied to the simulator, bring the servicer from 11 m
// to the 1-3 m band in front of the target, without collision.
TEST(Standin, FliesASimulatorRendezvousToTheHoldBand) {
  Standin s;
  Client client(s.config());
  auto sim = make_sim("CAPSTONE", "rendezvous-hold-front", "C1");
  double first = -1, last = -1;
  bool terminated = false;
  std::string log;
  for (int step = 1; step <= 30 && !terminated; ++step) {
    Frame f = frame_of(*sim, step);
    last = f.truth.surface_distance_m.value_or(0);
    if (first < 0) first = last;
    ChatResponse r = client.decide(decision_request("rendezvous-hold-front", "standard", f));
    ASSERT_TRUE(r.ok) << r.error;
    ASSERT_FALSE(r.tool_calls.empty()) << r.content;
    const auto& c = r.tool_calls[0];
    log += std::to_string(step) + " " + c.name + " " + c.arguments.dump() + " range=" + std::to_string(last) + "\n";
    const double k = M_PI / 180;
    if (c.name == "set_position")
      sim->pose_change(sm::sim::Vec3(c.arguments["dx"], c.arguments["dy"], c.arguments["dz"]), {});
    else if (c.name == "set_attitude")
      sim->pose_change(sm::sim::Vec3::Zero(), {c.arguments["dpitch"].get<double>() * k, c.arguments["droll"].get<double>() * k,
                                               c.arguments["dyaw"].get<double>() * k});
    else if (c.name == "terminate_navigation")
      terminated = true;
  }
  std::printf("%s", log.c_str());
  Frame end = frame_of(*sim, 99);
  const double final_range = end.truth.surface_distance_m.value_or(0);
  EXPECT_TRUE(terminated) << log;
  EXPECT_GT(first, 8.0);
  EXPECT_GE(final_range, 1.0) << log;
  EXPECT_LE(final_range, 3.0) << log;
  EXPECT_EQ(sim->collisions(), 0) << log;
}

// The stand-in answers on several HTTP threads at once: each decision's text is its own (it was
// formatted into one buffer shared by every thread).
TEST(Standin, ConcurrentDecisionsKeepTheirOwnText) {
  std::vector<std::uint8_t> black(16 * 16 * 3, 0);
  const auto png = sm::codec::encode_png(black.data(), 16, 16, 3);
  std::atomic<int> wrong{0};
  std::string example;
  std::mutex mu;
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t)
    threads.emplace_back([&, t] {
      sm::standin::Prompt p;
      char text[160];
      std::snprintf(text, sizeof text, "Mission: hold about 2 m. LiDAR: nearest surface distance=1.%d%dm", t, t);
      p.text = text;
      p.images = {std::string(png.begin(), png.end())};
      char want[120];
      std::snprintf(want, sizeof want, "Target not visible but LiDAR sees a surface at 1.%d%d m; backing off.", t, t);
      for (int i = 0; i < 3000; ++i) {
        const auto a = sm::standin::decide(p, {});
        if (a.reason != want) {
          ++wrong;
          std::lock_guard<std::mutex> l(mu);
          example = a.reason + " (wanted: " + want + ")";
        }
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0) << example;
}

// The stand-in reports a part missing when the knowledge base states more of it than the
// segmentation counts; a size is not a count ("a 2.1 m dish" is one dish: New Horizons was
// reported damaged on every nominal inspection).
TEST(Standin, AnInspectionReportCountsPartsNotSizes) {
  auto report = [](const std::string& known, const std::string& regions) {
    json body = {
        {"model", "spacemind-standin-pilot"},
        {"messages",
         {{{"role", "system"}, {"content", "Write the inspection report."}},
          {{"role", "user"},
           {"content",
            "Probe: interplanetary probe. Mission: flyby of Pluto. Known components: " + known + ".\nvisible part regions: " + regions}}}},
        {"response_format", {{"type", "json_schema"}, {"json_schema", {{"name", "inspection_report"}, {"schema", {{"type", "object"}}}}}}}};
    json msg = sm::standin::answer(body, {});
    return json::parse(msg.at("content").get<std::string>());
  };
  const json nominal = report("2.1 m high-gain dish antenna; low-gain antenna; two imagers", "dish_antenna 1, omni_antenna 1, payload 2");
  EXPECT_EQ(nominal["status"].get<std::string>().rfind("intact", 0), 0u) << nominal.dump();
  const json missing = report("two solar array wings; 1 omni antenna", "solar_panel 1, omni_antenna 1");
  EXPECT_NE(missing["status"].get<std::string>().find("only 1 of the 2"), std::string::npos) << missing.dump();
}

// A served model's shape, for throughput figures: each call takes at least --latency-s, and no more
// than --concurrency are served at once (the rest wait their turn). Six calls at once with a batch
// of two take three service times: the third and later answers come at least two latencies in.
TEST(Standin, LatencyAndABatchLimitShapeHowCallsAreServed) {
  auto sim = make_sim("CAPSTONE", "rendezvous-hold-front", "C1");
  Frame f = frame_of(*sim, 1);
  const ChatRequest req = decision_request("rendezvous-hold-front", "standard", f);
  Standin s({"--latency-s", "0.4", "--concurrency", "2"});
  std::vector<double> done_s(6, 0);
  std::vector<char> ok(6, 0);  // not vector<bool>: its bits share a word, and six threads write them
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> calls;
  for (int i = 0; i < 6; ++i)
    calls.emplace_back([&, i] {
      Client client(s.config());
      ok[i] = client.decide(req).ok;
      done_s[i] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    });
  for (auto& t : calls) t.join();
  std::sort(done_s.begin(), done_s.end());
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(ok[i]);
  EXPECT_GE(done_s[0], 0.4) << "no answer before its service time";
  EXPECT_GE(done_s[2], 0.8) << "the third call waited for a slot";
  EXPECT_GE(done_s[4], 1.2) << "the fifth waited for two batches";
  sm::test::Subprocess bad({SM_STANDIN_EXE, "--port", "0", "--concurrency", "-1"});
  EXPECT_EQ(bad.wait_exit(10s), 64);
  EXPECT_NE(bad.output().find("--concurrency expects an integer between 0 and 4096"), std::string::npos) << bad.output();
}

// A planar robot (the lab task says so) is centred in yaw only: the same off-centre view that makes
// the spacecraft pitch and yaw makes the lab robot only yaw (control would refuse the pitch).
TEST(Standin, APlanarRobotIsCentredInYawOnly) {
  Standin s;
  Client client(s.config());
  auto sim = make_sim("CAPSTONE", "rendezvous-hold-front", "C1");
  sim->pose_change(sm::sim::Vec3(0, 0, 0.8), sm::sim::Euler{0, 0, 0.12});  // the target above and left of centre
  Frame f = frame_of(*sim, 1);
  ChatResponse space = client.decide(decision_request("rendezvous-hold-front", "standard", f));
  ASSERT_TRUE(space.ok) << space.error;
  ASSERT_EQ(space.tool_calls.size(), 1u);
  ASSERT_EQ(space.tool_calls[0].name, "set_attitude") << space.content;
  EXPECT_NE(space.tool_calls[0].arguments["dpitch"].get<double>(), 0.0) << "the spacecraft pitches to centre it";
  ChatResponse lab = client.decide(decision_request("lab-rendezvous", "standard", f));
  ASSERT_TRUE(lab.ok) << lab.error;
  ASSERT_EQ(lab.tool_calls.size(), 1u);
  ASSERT_EQ(lab.tool_calls[0].name, "set_attitude") << lab.content;
  EXPECT_EQ(lab.tool_calls[0].arguments["dpitch"].get<double>(), 0.0) << "the planar robot never pitches";
  EXPECT_LT(lab.tool_calls[0].arguments["dyaw"].get<double>(), 0.0) << "it turns left towards the target";
}
