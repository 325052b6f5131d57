// The three reasoning modes' flows (step.hpp) with scripted model replies over real HTTP and a
// recording tool executor: no simulator, no bus. Malformed replies end in a repair or a safe hold.
#include <gtest/gtest.h>

#include "scripted_model.hpp"
#include "spacemind/vlm/json_text.hpp"
#include "step.hpp"

using nlohmann::json;
using sm::test::completion;
using sm::test::ScriptedModel;
using namespace sm::agent;

namespace {

json tools() {
  const json num = {{"type", "number"}};
  using sm::test::object_schema;
  return openai_tools(json::array({
      {{"name", "set_position"}, {"description", "move"}, {"inputSchema", object_schema({{"dx", num}, {"dy", num}, {"dz", num}})}},
      {{"name", "set_attitude"}, {"description", "turn"}, {"inputSchema", object_schema({{"dpitch", num}, {"droll", num}, {"dyaw", num}})}},
      {{"name", "terminate_navigation"}, {"description", "stop"}, {"inputSchema", object_schema({{"reason", {{"type", "string"}}}})}},
      {{"name", "image_bright"}, {"description", "brightness"}, {"inputSchema", object_schema(json::object())}},
      {{"name", "part_segmentation"}, {"description", "parts"}, {"inputSchema", object_schema(json::object())}},
  }));
}

struct Recorder {
  std::vector<std::pair<std::string, json>> calls;
  ToolExecutor executor() {
    return [this](const std::string& t, const json& a) {
      calls.emplace_back(t, a);
      ToolOutcome o;
      o.ok = true;
      o.text = t + " done";
      if (t == "part_segmentation") o.images.push_back({"\x89PNG\r\n\x1a\nSEGMENTATION", "image/png"});
      return o;
    };
  }
};

struct Fixture {
  ScriptedModel server;
  sm::vlm::Client client{config()};
  Recorder rec;
  ModePrompts prompts;
  Fixture() {
    prompts.main = {"MAIN SYSTEM", {"core-foundation"}, tools()};
    prompts.planner = {"PLANNER SYSTEM", {"mode-prospective-planner"}, json::array()};
    prompts.selector = {"SELECTOR SYSTEM", {"mode-prospective-selector"}, json::array()};
    client.sleeper = [](double) {};
  }
  sm::vlm::ModelConfig config() { return sm::test::scripted_config(server); }
  StepInput input(const std::string& mode) {
    StepInput in;
    in.mode = mode;
    in.task_text = "Mission: approach.\n\n[Sensor] LiDAR: 10 points | nearest surface distance=5.000m | center x=5.0, y=0, z=0m";
    in.memory = "[Memory]\nRecent steps:\nStep 1: set_position {\"dx\":1}";
    in.image = {"\x89PNG\r\n\x1a\nORIGINAL", "image/png"};
    in.prompts = &prompts;
    return in;
  }
  StepResult run(const StepInput& in) {
    StepRunner runner(client, rec.executor());
    return runner.run(in);
  }
  std::string user_text(std::size_t request) {
    std::string t;
    const json body = server.request(request);  // a named copy: never range-for over a temporary's member
    for (const auto& part : body["messages"][1]["content"])
      if (part["type"] == "text") t += part["text"].get<std::string>() + "\n";
    return t;
  }
  int images(std::size_t request) {
    int n = 0;
    const json body = server.request(request);
    for (const auto& part : body["messages"][1]["content"]) n += part["type"] == "image_url";
    return n;
  }
};

std::string call(const std::string& name, const std::string& args) { return completion("", {{name, args}}); }

}  // namespace

TEST(StandardMode, OneCallOneToolWithMemoryTaskAndImage) {
  Fixture f;
  f.server.push_ok(
      completion("closing in", {{"set_position", R"({"dx":1,"dy":0,"dz":0})"}, {"set_position", R"({"dx":2,"dy":0,"dz":0})"}}));
  StepResult r = f.run(f.input("standard"));
  ASSERT_TRUE(r.action);
  EXPECT_EQ(r.action->tool, "set_position");
  ASSERT_EQ(f.rec.calls.size(), 1u) << "exactly one motion per step";
  EXPECT_EQ(f.rec.calls[0].second["dx"], 1);
  EXPECT_EQ(r.analysis, "closing in");
  json req = f.server.request(0);
  EXPECT_EQ(req["messages"][0]["content"], "MAIN SYSTEM");
  EXPECT_EQ(req["messages"][1]["content"][0]["text"].get<std::string>().rfind("[Memory]", 0), 0u) << "memory first";
  EXPECT_EQ(req["messages"][1]["content"][1]["text"].get<std::string>().rfind("Mission:", 0), 0u) << "then the task";
  EXPECT_EQ(f.images(0), 1);
  EXPECT_EQ(req["tools"].size(), 5u);
}

TEST(StandardMode, APerceptionImageGetsAFollowUpCallWithBothImages) {
  Fixture f;
  f.server.push_ok(call("part_segmentation", "{}"));
  f.server.push_ok(completion("the panel is left", {{"set_attitude", R"({"dpitch":0,"droll":0,"dyaw":-5})"}}));
  StepResult r = f.run(f.input("standard"));
  ASSERT_EQ(f.server.requests(), 2u);
  EXPECT_EQ(f.images(1), 2) << "original and segmentation";
  EXPECT_NE(f.user_text(1).find("Original image plus segmentation image. Task: Mission: approach."), std::string::npos) << f.user_text(1);
  ASSERT_EQ(f.rec.calls.size(), 2u);
  EXPECT_EQ(f.rec.calls[0].first, "part_segmentation");
  EXPECT_EQ(r.action->tool, "set_attitude");
  EXPECT_NE(r.analysis.find("Visual follow-up (part_segmentation): the panel is left"), std::string::npos);
}

TEST(StandardMode, AnUnusableReplyIsRepairedOnceThenHeld) {
  Fixture f;
  f.server.push_ok(call("set_position", R"({"dx": "far"})"));
  f.server.push_ok(call("warp", "{}"));
  StepResult r = f.run(f.input("standard"));
  EXPECT_FALSE(r.action);
  EXPECT_TRUE(f.rec.calls.empty()) << "nothing unsafe is executed";
  EXPECT_EQ(f.server.requests(), 2u);
  EXPECT_NE(r.hold_reason.find("after one repair"), std::string::npos) << r.hold_reason;
}

TEST(StandardMode, AModelOutageIsAHoldNotACrash) {
  Fixture f;
  f.server.set_fallback({503, "{}", {}, 0});
  StepResult r = f.run(f.input("standard"));
  EXPECT_FALSE(r.action);
  EXPECT_TRUE(r.model_failed);
  EXPECT_NE(r.hold_reason.find("HTTP 503"), std::string::npos);
}

TEST(ReactMode, ThoughtActionObservationRoundsEndAtAMotion) {
  Fixture f;
  f.server.push_ok(completion("Thought: is it lit?\nAction: image_bright", {{"image_bright", "{}"}}));
  f.server.push_ok(completion("Thought: check the parts\nNext step I will segment", {{"part_segmentation", "{}"}}));
  f.server.push_ok(completion("Thought: go", {{"set_position", R"({"dx":1,"dy":0,"dz":0})"}}));
  StepResult r = f.run(f.input("react"));
  ASSERT_EQ(f.server.requests(), 3u);
  EXPECT_EQ(f.rec.calls.size(), 3u);
  EXPECT_EQ(r.action->tool, "set_position");
  const std::string second = f.user_text(1), third = f.user_text(2);
  EXPECT_NE(second.find("ReAct context from previous rounds:\nThought 1: is it lit?\nObservation 1: image_bright: image_bright done"),
            std::string::npos)
      << second;
  EXPECT_NE(third.find("Thought 2: check the parts\nObservation 2: part_segmentation: produced a derived local image view"),
            std::string::npos)
      << third;
  EXPECT_EQ(third.find("Next step I will"), std::string::npos) << "the thought is cut before the plan";
  EXPECT_EQ(f.images(2), 2) << "the derived view goes with the next round";
  EXPECT_NE(r.analysis.find("Round 3: Thought: go"), std::string::npos);
}

TEST(ReactMode, AtMostThreeRoundsAndRefusedSensingIsNotExecuted) {
  Fixture f;
  for (int i = 0; i < 3; ++i) f.server.push_ok(completion("Thought: look again", {{"image_bright", "{}"}}));
  StepInput in = f.input("react");
  in.sensing_blocked = true;
  StepResult r = f.run(in);
  EXPECT_EQ(f.server.requests(), 3u) << "no fourth round";
  EXPECT_TRUE(f.rec.calls.empty()) << "sensing is refused at the limit";
  EXPECT_FALSE(r.action);
  EXPECT_EQ(r.refusals.size(), 3u);
  EXPECT_NE(f.user_text(1).find("refused, the consecutive sensing limit is reached"), std::string::npos);
}

TEST(ProspectiveMode, APlanOfThreeThenASeparateSelectionCall) {
  Fixture f;
  json plan = {
      {"candidates",
       {{{"action", "set_position"}, {"args", {{"dx", 2}, {"dy", 0}, {"dz", 0}}}, {"predicted_outcome", "closer"}, {"risk", "medium"}},
        {{"action", "set_position"}, {"args", {{"dx", 1}, {"dy", 0}, {"dz", 0}}}, {"predicted_outcome", "a bit closer"}, {"risk", "low"}},
        {{"action", "image_bright"}, {"args", json::object()}, {"predicted_outcome", "know the light"}, {"risk", "low"}}}},
      {"reasoning", "approach"}};
  f.server.push_ok(completion("```json\n" + plan.dump() + "\n```"));
  f.server.push_ok(completion(R"({"selected": 1, "reasoning": "low risk"})"));
  StepResult r = f.run(f.input("prospective"));
  ASSERT_EQ(f.server.requests(), 2u);
  json planner = f.server.request(0), selector = f.server.request(1);
  EXPECT_FALSE(planner.contains("tools")) << "the planner answers in JSON text";
  EXPECT_EQ(planner["messages"][0]["content"], "PLANNER SYSTEM");
  EXPECT_EQ(planner["response_format"]["json_schema"]["name"], "prospective_plan");
  EXPECT_EQ(selector["messages"][0]["content"], "SELECTOR SYSTEM");
  EXPECT_EQ(selector["response_format"]["json_schema"]["name"], "prospective_selection");
  EXPECT_NE(f.user_text(1).find("\"predicted_outcome\": \"a bit closer\""), std::string::npos) << "the selector sees the candidates";
  ASSERT_EQ(f.rec.calls.size(), 1u);
  EXPECT_EQ(f.rec.calls[0].second["dx"], 1) << "candidate 1 executed";
  EXPECT_NE(r.analysis.find("Selected 1: low risk"), std::string::npos);
}

TEST(ProspectiveMode, MalformedPlansDegradeToADirectSelection) {
  for (const std::string& bad :
       {std::string("I think we should move forward."),
        json({{"candidates", {{{"action", "set_position"}, {"args", json::object()}, {"predicted_outcome", "x"}, {"risk", "low"}}}}})
            .dump(),
        json({{"plan", "none"}}).dump()}) {
    Fixture f;
    f.server.push_ok(completion(bad));
    f.server.push_ok(
        completion(R"j({"action": "set_attitude(dyaw)", "args": {"dpitch": 0, "droll": 0, "dyaw": 10}, "reasoning": "turn"})j"));
    StepResult r = f.run(f.input("prospective"));
    ASSERT_EQ(f.server.requests(), 2u) << bad;
    EXPECT_EQ(f.server.request(1)["response_format"]["json_schema"]["name"], "prospective_direct_selection");
    EXPECT_NE(f.user_text(1).find("No usable plan was produced"), std::string::npos);
    ASSERT_EQ(f.rec.calls.size(), 1u) << bad;
    EXPECT_EQ(f.rec.calls[0].first, "set_attitude") << "a '(...)' suffix on the action is stripped";
  }
}

TEST(ProspectiveMode, InvalidActionsAndSelectionsHoldSafely) {
  json plan = {{"candidates",
                {{{"action", "warp_drive"}, {"args", json::object()}, {"predicted_outcome", "instant"}, {"risk", "high"}},
                 {{"action", "set_position"}, {"args", {{"dx", "lots"}}}, {"predicted_outcome", "?"}, {"risk", "low"}},
                 {{"action", "set_position"}, {"args", {{"dx", 1}, {"dy", 0}, {"dz", 0}}}, {"predicted_outcome", "ok"}, {"risk", "low"}}}},
               {"reasoning", "r"}};
  struct Case {
    std::string selection, expect;
  };
  for (const Case& c : {Case{R"({"selected": 0, "reasoning": "fast"})", "invalid action: unknown tool 'warp_drive'"},
                        Case{R"({"selected": 1, "reasoning": "x"})", "invalid action: set_position: "},
                        Case{R"({"selected": "first", "reasoning": "x"})", "invalid selection"},
                        Case{R"({"selected": 7, "reasoning": "x"})", "invalid selection index 7"}, Case{"no idea", "invalid selection"}}) {
    Fixture f;
    f.server.push_ok(completion(plan.dump()));
    f.server.push_ok(completion(c.selection));
    StepResult r = f.run(f.input("prospective"));
    EXPECT_FALSE(r.action) << c.selection;
    EXPECT_TRUE(f.rec.calls.empty()) << c.selection;
    EXPECT_NE(r.hold_reason.find(c.expect), std::string::npos) << c.selection << " -> " << r.hold_reason;
  }
}

TEST(ProspectiveMode, APlannerOutageStillGetsADirectSelection) {
  Fixture f;
  f.server.push({503, "{}", {}, 0});
  f.server.push_ok(completion(R"j({"action": "terminate_navigation", "args": {"reason": "holding at 2 m"}, "reasoning": "done"})j"));
  StepResult r = f.run(f.input("prospective"));
  ASSERT_TRUE(r.action);
  EXPECT_EQ(r.action->tool, "terminate_navigation");
  EXPECT_FALSE(r.model_failed);
}
