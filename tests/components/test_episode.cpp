// The episode logic (components/agent/src/episode.hpp) driven through its interfaces with fakes:
// no DDS, no HTTP, no simulator. Each test names one rule of the episode and checks what the
// runner sent to its tools, memory, routing and sink.
#include <gtest/gtest.h>

#include <deque>

#include "episode.hpp"
#include "spacemind/paths.hpp"

using namespace sm::agent;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------- fakes

sm::vlm::ChatResponse tool_call(const std::string& name, json args, const std::string& text = "") {
  sm::vlm::ChatResponse r;
  r.ok = true;
  r.content = text;
  sm::vlm::ToolCall c;
  c.id = "call_1";
  c.name = name;
  c.raw_arguments = args.dump();
  c.arguments = args;
  r.tool_calls.push_back(c);
  r.latency_s = 0.01;
  return r;
}
sm::vlm::ChatResponse failure(const std::string& why) {
  sm::vlm::ChatResponse r;
  r.error = why;
  return r;
}

struct FakeModel : sm::vlm::Model {
  std::deque<sm::vlm::ChatResponse> script;
  std::vector<sm::vlm::ChatRequest> requests;
  int prepared = 0;
  sm::vlm::ChatResponse next(const sm::vlm::ChatRequest& r) {
    requests.push_back(r);
    if (script.empty()) return failure("script exhausted");
    auto x = script.front();
    script.pop_front();
    return x;
  }
  sm::vlm::ChatResponse chat(const sm::vlm::ChatRequest& r) override { return next(r); }
  sm::vlm::ChatResponse decide(const sm::vlm::ChatRequest& r) override { return next(r); }
  void prepare(const sm::vlm::Image&) override { ++prepared; }
};

// A world where each executed motion produces a newer frame, unless told otherwise.
struct FakeWorld : Observations, ToolLayer {
  std::uint64_t stamp = 1000;
  bool frame_at_start = true, capture_on_motion = true, tools_ready = true;
  std::optional<Ledger> topic_ledger;
  Ledger control{0, 0, "m", 0, 0};  // control's ledger, as its motion replies give it
  std::uint64_t next_command = 0;
  std::vector<std::pair<std::string, json>> calls;
  std::optional<Observation> current;

  FakeWorld() { capture(); }
  void capture() {
    Observation o;
    o.stamp = ++stamp;
    o.arrival_wall_ns = static_cast<std::int64_t>(o.stamp);
    o.name = std::to_string(o.stamp) + ".png";
    o.image = {"\x89PNG\r\n\x1a\nFRAME" + std::to_string(o.stamp), "image/png"};
    current = o;
  }
  // Observations
  std::optional<Observation> next(std::uint64_t after, double) override {
    if (!frame_at_start && after == 0 && calls.empty()) return std::nullopt;
    if (current && current->stamp > after) return current;
    return std::nullopt;
  }
  std::optional<sm::lidar::Summary> lidar_for(std::uint64_t) override { return sm::lidar::summarize(std::vector<float>{5.0f, 0, 0}); }
  std::optional<Ledger> ledger() override { return topic_ledger; }
  // ToolLayer
  bool ready(double) override { return tools_ready; }
  std::optional<json> list(double) override {
    json num = {{"type", "number"}};
    auto obj = [](json props, std::vector<std::string> req) {
      return json{{"type", "object"}, {"properties", props}, {"required", req}, {"additionalProperties", false}};
    };
    return json{
        {"tools",
         {{{"name", "set_position"},
           {"description", "move"},
           {"inputSchema", obj({{"dx", num}, {"dy", num}, {"dz", num}}, {"dx", "dy", "dz"})}},
          {{"name", "set_attitude"},
           {"description", "turn"},
           {"inputSchema", obj({{"dpitch", num}, {"droll", num}, {"dyaw", num}}, {"dpitch", "droll", "dyaw"})}},
          {{"name", "terminate_navigation"}, {"description", "stop"}, {"inputSchema", obj({{"reason", {{"type", "string"}}}}, {"reason"})}},
          {{"name", "knowledge_base"}, {"description", "facts"}, {"inputSchema", obj(json::object(), {})}},
          {{"name", "part_segmentation"}, {"description", "parts"}, {"inputSchema", obj(json::object(), {})}}}}};
  }
  ToolOutcome call(const std::string& tool, const json& args) override {
    calls.emplace_back(tool, args);
    ToolOutcome o;
    o.ok = true;
    o.text = tool + " done";
    if (tool == "set_position" || tool == "set_attitude") {
      const std::uint64_t id = ++next_command;
      if (tool == "set_position") {
        const double dx = args.value("dx", 0.0), dy = args.value("dy", 0.0), dz = args.value("dz", 0.0);
        control.used += std::sqrt(dx * dx + dy * dy + dz * dz);
      }
      control.motions += 1;
      control.last_command_id = id;
      if (!capture_on_motion) {
        o.ok = false;
        o.structured = {{"command_id", id}, {"sent", true}, {"completed", false}, {"delta_v", control.to_json()}};
        return o;
      }
      capture();
      o.structured = {{"command_id", id}, {"observation_stamp_ns", current->stamp}, {"completed", true}, {"delta_v", control.to_json()}};
    }
    return o;
  }
};

struct FakeMemory : MemoryService {
  bool up = true;
  std::vector<unsigned> asked;
  bool ready(double) override { return up; }
  std::optional<std::string> context(const std::string&, unsigned through) override {
    asked.push_back(through);
    return "[Memory] through step " + std::to_string(through);
  }
};

struct FakeRouting : SkillRouting {
  bool answers = true;
  std::vector<RouteQuery> queries;
  bool ready(double) override { return true; }
  std::optional<Route> route(const RouteQuery& q, std::string* error) override {
    queries.push_back(q);
    if (!answers) {
      *error = "the skill gateway did not answer within 180 s";
      return std::nullopt;
    }
    return Route{"task-rendezvous", {"distance-strategy"}, q.declared_only ? "declared" : "routed", q.declared_only};
  }
};

struct RecordingSink : EpisodeSink {
  std::vector<sm::StepRecord> steps;
  std::vector<sm::EpisodeStatus> statuses;
  std::vector<std::string> events;
  std::vector<unsigned> key_frames;
  bool ready(double) override { return true; }
  void step(sm::StepRecord& r) override { steps.push_back(r); }
  void status(sm::EpisodeStatus& s) override { statuses.push_back(s); }
  void event(sm::Severity, const std::string& id, const std::string& m) override { events.push_back(id + ": " + m); }
  void key_frame(unsigned step, const Observation&) override { key_frames.push_back(step); }
  void count(const std::string&) override {}
  json summary() const { return json::parse(statuses.back().summary_json()); }
};

struct Skills {
  std::vector<sm::skills::Skill> catalogue = sm::skills::load_catalogue(std::string());
  sm::tools::ToolProfiles profiles = sm::tools::ToolProfiles::load(sm::paths::config_file("tool_profiles.json"), {});
  sm::skills::Manifest manifest = sm::skills::load_manifest(sm::paths::config_file("manifest.json"), catalogue, profiles.names());
};
const Skills& skills() {
  static Skills s;
  return s;
}

struct Episode {
  FakeModel model;
  FakeWorld world;
  FakeMemory memory;
  FakeRouting routing;
  RecordingSink sink;
  SteadyClock clock;
  EpisodeConfig cfg;
  std::atomic<bool> abort{false};
  Episode() {
    cfg.episode_id = "test-episode";
    cfg.model_alias = "fake";
    cfg.startup_timeout_s = 1;
  }
  sm::EpisodeStatus run() {
    EpisodeRunner r(cfg, skills().manifest, skills().catalogue, skills().profiles,
                    Interfaces{model, world, world, memory, routing, sink, clock});
    return r.run(abort);
  }
};

json move(double dx) { return {{"dx", dx}, {"dy", 0.0}, {"dz", 0.0}}; }

}  // namespace

TEST(Episode, AMoveThenTerminateEndsSucceededWithOneRecordPerStep) {
  Episode e;
  e.model.script = {tool_call("set_position", move(3.0), "closing"), tool_call("set_position", move(0.5)),
                    tool_call("terminate_navigation", {{"reason", "holding at 2 m"}})};
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_SUCCEEDED);
  ASSERT_EQ(e.sink.steps.size(), 3u);
  EXPECT_EQ(e.sink.steps[0].tool(), "set_position");
  EXPECT_EQ(e.sink.steps[0].reasoning(), "closing");
  EXPECT_EQ(e.sink.steps[2].tool(), "terminate_navigation");
  EXPECT_DOUBLE_EQ(e.sink.steps[0].range_m(), 5.0) << "the LiDAR summary of the step's frame";
  EXPECT_EQ(e.memory.asked, (std::vector<unsigned>{1, 2})) << "memory through the previous step, from step 2 on";
  EXPECT_EQ(e.sink.key_frames, (std::vector<unsigned>{1, 3})) << "the first and the last frame";
  EXPECT_EQ(e.sink.statuses.front().state(), sm::EPISODE_STARTING);
  EXPECT_EQ(e.sink.summary()["termination_reason"], "holding at 2 m");
  EXPECT_EQ(e.model.prepared, 1) << "the model client is prepared once, before step 1";
  // each step's image is the newest frame: step 2 sees the frame captured after step 1's move
  EXPECT_NE(e.model.requests[1].images[0].bytes, e.model.requests[0].images[0].bytes);
}

TEST(Episode, TheDeltaVFiguresAreControlsLedgerNeverRecounted) {
  Episode e;
  e.model.script = {tool_call("set_position", {{"dx", 0.6}, {"dy", 0.8}, {"dz", 0.0}}),
                    tool_call("set_attitude", {{"dpitch", 0}, {"droll", 0}, {"dyaw", 5}}),
                    tool_call("terminate_navigation", {{"reason", "done"}})};
  e.world.control.used = 10.0;  // whatever control says, the agent reports: it never adds up arguments itself
  auto s = e.run();
  ASSERT_EQ(e.sink.steps.size(), 3u);
  EXPECT_DOUBLE_EQ(e.sink.steps[0].delta_v_used(), 11.0);
  EXPECT_EQ(e.sink.steps[0].delta_v_unit(), "m");
  EXPECT_DOUBLE_EQ(e.sink.steps[1].delta_v_used(), 11.0) << "a rotation: the ledger as control reported it";
  EXPECT_DOUBLE_EQ(s.delta_v_used(), 11.0);
  EXPECT_EQ(e.sink.summary()["delta_v"]["last_command_id"], 2) << "the referee waits for control's ledger of this command";
}

TEST(Episode, TheBudgetLineComesFromControlsLedgerBeforeTheFirstMove) {
  Episode e;
  e.world.topic_ledger = Ledger{0, 19.7, "m", 0, 0};
  e.model.script = {tool_call("terminate_navigation", {{"reason", "done"}})};
  e.run();
  ASSERT_FALSE(e.model.requests.empty());
  const std::string text = e.model.requests[0].text.back();
  EXPECT_NE(text.find("Delta-v budget 19.70 m, used 0.00 m, remaining 19.70 m"), std::string::npos) << text;
}

TEST(Episode, ALedgerOverTheBudgetEndsTheEpisode) {
  Episode e;
  e.world.control = Ledger{4.5, 5.0, "m/s", 0, 0};
  e.model.script = {tool_call("set_position", move(1.0))};
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_FAILED);
  EXPECT_EQ(s.failure(), "delta_v_exceeded");
  EXPECT_EQ(s.delta_v_unit(), "m/s");
}

TEST(Episode, RoutingHappensOnlyInTheGatewayAndItsSilenceAbortsTheEpisode) {
  Episode e;
  e.routing.answers = false;
  e.model.script = {tool_call("set_position", move(1.0))};
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_ABORTED);
  EXPECT_NE(e.sink.summary()["detail"].get<std::string>().find("no skill route: the skill gateway did not answer"), std::string::npos)
      << "no local fallback: the gateway owns routing and its fallback";
  EXPECT_TRUE(e.world.calls.empty()) << "nothing moved";
  EXPECT_TRUE(e.model.requests.empty());
}

TEST(Episode, RoutingOffAsksTheGatewayForTheDeclaredSkills) {
  Episode e;
  e.cfg.route = false;
  e.model.script = {tool_call("terminate_navigation", {{"reason", "done"}})};
  e.run();
  ASSERT_EQ(e.routing.queries.size(), 1u);
  EXPECT_TRUE(e.routing.queries[0].declared_only);
  EXPECT_EQ(e.routing.queries[0].tool_profile, "hybrid_nav");
  EXPECT_TRUE(std::is_sorted(e.routing.queries[0].visible_tools.begin(), e.routing.queries[0].visible_tools.end()));
  EXPECT_NE(e.model.requests[0].system.find("task-rendezvous"), std::string::npos) << "the routed skill is in the system prompt";
}

TEST(Episode, AMissingServiceAbortsBeforeAnythingMoves) {
  Episode e;
  e.world.tools_ready = false;
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_ABORTED);
  EXPECT_EQ(e.sink.summary()["detail"], "no tools endpoint (tools.Tools)");
  Episode m;
  m.memory.up = false;
  EXPECT_EQ(m.run().state(), sm::EPISODE_ABORTED);
  EXPECT_EQ(m.sink.summary()["detail"], "no memory component");
}

TEST(Episode, ABackendWithoutAFirstFrameIsAskedForOneWithAZeroMotion) {
  Episode e;
  e.world.frame_at_start = false;
  e.world.current.reset();
  e.model.script = {tool_call("terminate_navigation", {{"reason", "done"}})};
  auto s = e.run();
  ASSERT_FALSE(e.world.calls.empty());
  EXPECT_EQ(e.world.calls[0].first, "set_position");
  EXPECT_EQ(e.world.calls[0].second, move(0.0)) << "a zero motion, not a step";
  EXPECT_EQ(s.state(), sm::EPISODE_SUCCEEDED);
  EXPECT_EQ(e.sink.steps.size(), 1u);
}

TEST(Episode, AMotionWithoutItsObservationEndsAsSensorLoss) {
  Episode e;
  e.world.capture_on_motion = false;
  e.cfg.observation_timeout_s = 0.1;
  e.model.script = {tool_call("set_position", move(1.0))};
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_ABORTED);
  EXPECT_NE(e.sink.summary()["detail"].get<std::string>().find("sensor_loss: no new observation"), std::string::npos);
  EXPECT_DOUBLE_EQ(s.delta_v_used(), 1.0) << "the unobserved motion was sent and counted by control";
}

TEST(Episode, StepsWithoutAnActionEndTheEpisodeAtTheLimitOnTheSameFrame) {
  Episode e;
  e.cfg.no_action_limit = 3;
  e.model.script = {failure("HTTP 500"), failure("HTTP 500"), failure("HTTP 500")};
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_FAILED);
  EXPECT_EQ(s.failure(), "no_tool_calls");
  ASSERT_EQ(e.sink.steps.size(), 3u);
  EXPECT_EQ(e.model.requests[0].images[0].bytes, e.model.requests[2].images[0].bytes) << "nothing moved: the same observation";
  EXPECT_TRUE(e.world.calls.empty());
}

TEST(Episode, ConsecutiveSensingIsWarnedThenRefused) {
  Episode e;
  e.cfg.sensing_warn_after = 2;
  e.cfg.sensing_limit = 3;
  e.model.script = {tool_call("knowledge_base", json::object()), tool_call("knowledge_base", json::object()),
                    tool_call("knowledge_base", json::object()), tool_call("knowledge_base", json::object()),
                    tool_call("terminate_navigation", {{"reason", "done"}})};
  e.run();
  ASSERT_GE(e.model.requests.size(), 4u);
  EXPECT_NE(e.model.requests[2].text.back().find("WARNING: you have called knowledge_base 2 times in a row"), std::string::npos);
  int sensed = 0;
  for (const auto& c : e.world.calls) sensed += c.first == "knowledge_base";
  EXPECT_EQ(sensed, 3) << "the fourth sensing call is refused";
  EXPECT_NE(e.sink.steps[3].result_text().find("refused, the consecutive sensing limit is reached"), std::string::npos);
}

TEST(Episode, TheStepLimitEndsTheEpisodeAsATimeout) {
  Episode e;
  e.cfg.max_steps = 2;
  e.model.script = {tool_call("set_position", move(0.5)), tool_call("set_position", move(0.5))};
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_FAILED);
  EXPECT_EQ(s.failure(), "timeout");
  EXPECT_EQ(e.sink.steps.size(), 2u);
}

TEST(Episode, AnAbortEndsTheEpisodeAsAborted) {
  Episode e;
  e.abort = true;
  auto s = e.run();
  EXPECT_EQ(s.state(), sm::EPISODE_ABORTED);
  EXPECT_TRUE(e.model.requests.empty());
}

// Self-evolution: the learned skills retrieved for an episode are in every prompt of it, in the
// compact Intent/Trigger/Rule form, byte-identical from step to step, and the episode records
// which (and which version) it applied.
TEST(Episode, LearnedSkillsAreInEveryPromptOfTheEpisodeAndRecorded) {
  Episode e;
  const std::string text =
      "---\nname: close-steps\ndescription: \"Learned create skill\"\nsource: learned\ntask_scope: [\"rendezvous-hold-front\"]\n"
      "run_mode_scope: [\"standard\"]\ntrigger_condition: \"the range is under 4 m\"\ndecision_type: create\nversion: 2\n"
      "origin_episode_id: \"e1\"\nbase_snapshot_id: \"b\"\nstatus: active\n---\n# Intent\nStop overshooting.\n\n# Trigger\nthe range is "
      "under 4 m\n\n"
      "# Rule\nUse steps of at most 1 m.\n\n# Constraints\nStay within the step limit.\n\n# Evidence\nEpisode e1.\n";
  e.cfg.learned.push_back(sm::skills::parse_skill(text, "close-steps/SKILL.md", "close-steps"));
  e.cfg.learned_scores.push_back(7.2);
  e.model.script = {tool_call("set_position", move(1.0)), tool_call("set_position", move(0.5)),
                    tool_call("terminate_navigation", {{"reason", "holding"}})};
  e.run();
  ASSERT_EQ(e.model.requests.size(), 3u);
  EXPECT_NE(e.model.requests[0].system.find("Rule:\nUse steps of at most 1 m."), std::string::npos) << e.model.requests[0].system;
  EXPECT_EQ(e.model.requests[0].system.find("Episode e1."), std::string::npos) << "the evidence stays in the file, not the prompt";
  for (const auto& r : e.model.requests) EXPECT_EQ(r.system, e.model.requests[0].system) << "byte-identical within the episode";
  const json start = json::parse(e.sink.statuses.front().summary_json());
  ASSERT_EQ(start["learned_skills"].size(), 1u);
  EXPECT_EQ(start["learned_skills"][0]["name"], "close-steps");
  EXPECT_EQ(start["learned_skills"][0]["version"], 2);
  ASSERT_EQ(e.routing.queries.size(), 1u);
  EXPECT_EQ(e.routing.queries[0].learned, std::vector<std::string>{"close-steps@2"}) << "the route's record will list it";
  Episode plain;
  plain.model.script = {tool_call("terminate_navigation", {{"reason", "holding"}})};
  plain.run();
  EXPECT_EQ(plain.model.requests[0].system.find("close-steps"), std::string::npos);
}

// Every task whose evaluation profile is the inspection one ends with the structured report, the
// lab's inspection too: the agent asked for the report only when the task was named
// inspection-diagnosis, so a lab-inspection episode ended without one.
TEST(Episode, AnInspectionEndsWithTheReportWhateverTheTaskIsCalled) {
  for (const char* task : {"inspection-diagnosis", "lab-inspection"}) {
    SCOPED_TRACE(task);
    Episode e;
    e.cfg.task = task;
    sm::vlm::ChatResponse report;
    report.ok = true;
    report.content =
        R"({"type":"small satellite","components":"two solar wings","appearance":"gold foil","function":"science","status":"intact"})";
    e.model.script = {tool_call("terminate_navigation", {{"reason", "A small satellite with two solar wings; it looks intact."}}), report};
    auto s = e.run();
    EXPECT_EQ(s.state(), sm::EPISODE_SUCCEEDED);
    const json summary = e.sink.summary();
    ASSERT_TRUE(summary.contains("report")) << summary.dump();
    EXPECT_EQ(summary["report"].value("components", ""), "two solar wings") << summary.dump();
    EXPECT_EQ(e.model.requests.back().call_type, "inspection_report");
  }
}
