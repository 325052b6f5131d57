// The skill gateway: routing rules with scripted model replies (plain logic), and the component on
// a real bus calling a scripted OpenAI-compatible endpoint over real HTTP, replying with a
// SkillRoute and publishing the same record.
#include <gtest/gtest.h>

#include <condition_variable>
#include <map>

#include "scripted_model.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/skill_gateway/router.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "support/components.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using namespace sm::skills;
using nlohmann::json;

namespace {

struct World {
  std::vector<Skill> catalogue = load_catalogue({sm::test::source_dir() + "/skills"});
  sm::tools::ToolProfiles profiles = sm::tools::ToolProfiles::load(sm::tools::default_tool_profiles_file(), {});
  Manifest manifest = load_manifest(default_manifest_file(), catalogue, profiles.names());
  RouteInput input(const std::string& task, const std::string& profile = "hybrid_nav", const std::string& mode = "standard") {
    RouteInput in;
    in.task_name = task;
    in.user_task = manifest.tasks.count(task) ? manifest.tasks.at(task).user_task : "look at the thing";
    in.mode = mode;
    in.tool_profile = profile;
    in.visible_tools = profiles.find(profile)->allowed_tools;
    std::sort(in.visible_tools.begin(), in.visible_tools.end());
    return in;
  }
};

World& world() {
  static World w;
  return w;
}

// The skill gateway on a bus of its own (a domain per test), calling a scripted endpoint over real
// HTTP, and the agent's side of the route service.
struct GatewayOnABus {
  explicit GatewayOnABus(std::map<std::string, std::string> params) {
    sm::test::use_loopback_transport();
    const int domain = sm::test::unique_domain();
    host = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain, "flight", ""});
    agent = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain, "agent", ""});
    params["base_url"] = server.base_url();
    gw = sm::test::start_component(*host, "skill_gateway.Gateway", "skill_gateway", params, "flight");
    client = std::make_unique<sm::bus::Client<sm::RouteRequest, sm::SkillRoute>>(*agent, sm::topics::kRouteService);
  }
  ~GatewayOnABus() {
    if (gw) gw->stop();
  }
  sm::test::ScriptedModel server;
  std::unique_ptr<sm::bus::Participant> host, agent;
  std::unique_ptr<sm::Component> gw;
  std::unique_ptr<sm::bus::Client<sm::RouteRequest, sm::SkillRoute>> client;
};

}  // namespace

TEST(Router, AcceptsAValidRoute) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(world().input("rendezvous-hold-front"),
                    std::string(R"({"primary_skill": "task-rendezvous", "helper_skills": ["distance-strategy"], "reason": "front hold"})"));
  EXPECT_FALSE(d.fallback_used);
  EXPECT_EQ(d.primary, "task-rendezvous");
  EXPECT_EQ(d.helpers, std::vector<std::string>{"distance-strategy"});
  EXPECT_EQ(d.reason, "front hold");
  EXPECT_EQ(d.candidate_count, 8);
}

TEST(Router, AcceptsJsonInAFenceAndFillsAnEmptyReason) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(world().input("search-then-approach"),
                    std::string("```json\n{\"primary_skill\": \"task-search-approach\", \"helper_skills\": [\"target-recovery\", "
                                "\"target-recovery\"], \"reason\": \"\"}\n```"));
  EXPECT_FALSE(d.fallback_used);
  EXPECT_EQ(d.helpers, std::vector<std::string>{"target-recovery"}) << "duplicates removed";
  EXPECT_EQ(d.reason, "router_selected_skills");
}

TEST(Router, AnInventedSkillFallsBackToTheTasksDeclaredSkills) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(world().input("rendezvous-hold-front"), std::string(R"({"primary_skill": "task-docking", "helper_skills": []})"));
  EXPECT_TRUE(d.fallback_used);
  EXPECT_EQ(d.primary, "task-rendezvous");
  EXPECT_EQ(d.helpers, std::vector<std::string>{"distance-strategy"});
  EXPECT_NE(d.reason.find("router_invalid_selection"), std::string::npos);
  EXPECT_NE(d.reason.find("task-docking"), std::string::npos);
}

TEST(Router, TwoTaskSkillsFallBack) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(world().input("inspection-diagnosis"),
                    std::string(R"({"primary_skill": "task-inspection", "helper_skills": ["task-rendezvous"], "reason": "both"})"));
  EXPECT_TRUE(d.fallback_used);
  EXPECT_EQ(d.primary, "task-inspection");
  EXPECT_EQ(d.helpers, std::vector<std::string>{"perception-strategy"});
  EXPECT_NE(d.reason.find("second task skill"), std::string::npos) << d.reason;
}

TEST(Router, TooManyHelpersFallBack) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(
      world().input("search-then-approach"),
      std::string(
          R"({"primary_skill": "task-search-approach", "helper_skills": ["target-recovery", "distance-strategy", "perception-strategy"], "reason": "all"})"));
  EXPECT_TRUE(d.fallback_used);
  EXPECT_EQ(d.primary, "task-search-approach");
  EXPECT_EQ(d.helpers, (std::vector<std::string>{"target-recovery", "distance-strategy"}));
  EXPECT_NE(d.reason.find("3 helper skills, at most 2"), std::string::npos) << d.reason;
}

TEST(Router, NonJsonAndNoReplyFallBackAsInvalidJson) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(world().input("fly-around-above"), std::string("I would pick the fly-around skill."));
  EXPECT_TRUE(d.fallback_used);
  EXPECT_EQ(d.primary, "task-fly-around");
  EXPECT_EQ(d.reason.rfind("router_invalid_json", 0), 0u);
  EXPECT_EQ(d.raw_response, "I would pick the fly-around skill.");
  auto t = r.decide(world().input("fly-around-above"), std::nullopt, "transport: Timeout was reached");
  EXPECT_TRUE(t.fallback_used);
  EXPECT_EQ(t.primary, "task-fly-around");
  EXPECT_NE(t.reason.find("Timeout"), std::string::npos);
}

TEST(Router, ASkillMustFitTheVisibleTools) {
  Router r(world().manifest, world().catalogue);
  const std::string reply = R"({"primary_skill": "task-rendezvous", "helper_skills": ["compute-strategy"], "reason": "math"})";
  auto hidden = r.decide(world().input("rendezvous-hold-front", "hybrid_nav"), reply);
  EXPECT_TRUE(hidden.fallback_used);
  EXPECT_NE(hidden.reason.find("needs tool 'execute_code'"), std::string::npos) << hidden.reason;
  auto shown = r.decide(world().input("rendezvous-hold-front", "hybrid_nav_with_code"), reply);
  EXPECT_FALSE(shown.fallback_used) << shown.reason;
  EXPECT_EQ(shown.helpers, std::vector<std::string>{"compute-strategy"});
}

TEST(Router, AFreeTaskFallsBackToTheGatewayFallbackSkill) {
  Router r(world().manifest, world().catalogue);
  auto d = r.decide(world().input(""), std::string("nope"));
  EXPECT_TRUE(d.fallback_used);
  EXPECT_EQ(d.primary, "task-rendezvous");
  EXPECT_TRUE(d.helpers.empty());
}

TEST(Router, TheRoutingMessageCarriesTaskModeToolsAndCatalogue) {
  Router r(world().manifest, world().catalogue);
  json m = r.user_message(world().input("rendezvous-hold-front", "ablation_minimal", "react"));
  EXPECT_EQ(m["task_name"], "rendezvous-hold-front");
  EXPECT_EQ(m["task_kind"], "predefined");
  EXPECT_EQ(m["task_family"], "relative-hold");
  EXPECT_EQ(m["run_mode"], "react");
  EXPECT_EQ(m["tool_profile"], "ablation_minimal");
  auto tools = m["allowed_tools"].get<std::vector<std::string>>();
  EXPECT_TRUE(std::is_sorted(tools.begin(), tools.end()));
  EXPECT_EQ(m["max_helper_skills"], 2);
  ASSERT_EQ(m["skill_catalog"].size(), 8u);
  EXPECT_EQ(m["skill_catalog"][0]["name"], "task-rendezvous");
  EXPECT_EQ(m["skill_catalog"][7]["allowed_tools_hint"], json::array({"execute_code"}));
  EXPECT_EQ(r.user_message(world().input(""))["task_kind"], "freeform");
}

// ---------------------------------------------------------------- the component

namespace {

struct Scenario {
  const char* name;
  sm::test::ScriptedReply reply;
  const char* task;
  const char* profile;
  const char* expect_primary;
  std::vector<std::string> expect_helpers;
  bool expect_fallback;
  const char* expect_reason;
};

}  // namespace

TEST(SkillGatewayComponent, EveryScriptedReplyEndsInItsRouteAndARecord) {
  using sm::test::completion;
  GatewayOnABus rig({{"model_timeout_s", "0.5"}, {"model_attempts", "1"}});
  ASSERT_TRUE(rig.gw);
  auto& server = rig.server;
  auto& agent = *rig.agent;
  std::mutex mu;
  std::condition_variable cv;
  std::vector<sm::SkillRoute> records;
  sm::bus::Reader<sm::SkillRoute> reader(agent, sm::topics::kSkillRoute, sm::bus::QosPreset::State, [&](const sm::SkillRoute& r) {
    std::lock_guard<std::mutex> lock(mu);
    records.push_back(r);
    cv.notify_all();
  });
  auto& client = *rig.client;
  ASSERT_TRUE(client.wait_for_service(10s));
  ASSERT_TRUE(reader.wait_for_match(1, 10s));

  const std::vector<Scenario> scenarios = {
      {"valid",
       {200, completion(R"({"primary_skill":"task-rendezvous","helper_skills":["distance-strategy"],"reason":"hold in front"})"), {}, 0},
       "rendezvous-hold-front",
       "",
       "task-rendezvous",
       {"distance-strategy"},
       false,
       "hold in front"},
      {"invented skill",
       {200, completion(R"({"primary_skill":"task-docking","helper_skills":[],"reason":"x"})"), {}, 0},
       "rendezvous-hold-front",
       "",
       "task-rendezvous",
       {"distance-strategy"},
       true,
       "router_invalid_selection"},
      {"two task skills",
       {200, completion(R"({"primary_skill":"task-search-approach","helper_skills":["task-rendezvous"],"reason":"x"})"), {}, 0},
       "search-then-approach",
       "",
       "task-search-approach",
       {"target-recovery", "distance-strategy"},
       true,
       "router_invalid_selection"},
      {"too many helpers",
       {200,
        completion(
            R"({"primary_skill":"task-inspection","helper_skills":["perception-strategy","distance-strategy","target-recovery"],"reason":"x"})"),
        {},
        0},
       "inspection-diagnosis",
       "",
       "task-inspection",
       {"perception-strategy"},
       true,
       "router_invalid_selection"},
      {"compute without execute_code",
       {200, completion(R"({"primary_skill":"task-rendezvous","helper_skills":["compute-strategy"],"reason":"x"})"), {}, 0},
       "rendezvous-hold-front",
       "vision_only",
       "task-rendezvous",
       {"distance-strategy"},
       true,
       "needs tool 'execute_code'"},
      {"non-JSON",
       {200, completion("Use the rendezvous skill, obviously."), {}, 0},
       "fly-around-above",
       "",
       "task-fly-around",
       {"distance-strategy"},
       true,
       "router_invalid_json"},
      {"timeout",
       {200, completion(R"({"primary_skill":"task-rendezvous","helper_skills":[],"reason":"late"})"), {}, 3.0},
       "rendezvous-hold-front",
       "",
       "task-rendezvous",
       {"distance-strategy"},
       true,
       "router_invalid_json: transport"},
  };
  for (const auto& s : scenarios) {
    SCOPED_TRACE(s.name);
    server.push(s.reply);
    const std::size_t before = server.requests();
    sm::RouteRequest req;
    req.episode_id(std::string("ep-") + s.name);
    req.task(s.task);
    req.mode("standard");
    req.tool_profile(s.profile);
    req.learned_skills({"close-steps@2"});
    auto rep = client.call(req, 15s);
    ASSERT_TRUE(rep.has_value());
    EXPECT_EQ(rep->error(), "");
    EXPECT_EQ(rep->task_skill(), s.expect_primary);
    EXPECT_EQ(rep->helper_skills(), s.expect_helpers);
    EXPECT_EQ(rep->fallback_used(), s.expect_fallback);
    EXPECT_NE(rep->reason().find(s.expect_reason), std::string::npos) << rep->reason();
    EXPECT_EQ(rep->candidate_count(), 8u);
    EXPECT_EQ(server.requests(), before + 1) << "exactly one routing call";
    json body = server.request(before);
    EXPECT_FALSE(body.contains("tools")) << "the routing call is text-only";
    EXPECT_EQ(body["messages"][0]["role"], "system");
    EXPECT_NE(body["messages"][0]["content"].get<std::string>().find("skill gateway"), std::string::npos);
    json msg = json::parse(body["messages"][1]["content"][0]["text"].get<std::string>());
    EXPECT_EQ(msg["task_name"], s.task);
    EXPECT_EQ(body["messages"][1]["content"].size(), 1u) << "no image";
    // the same decision is published as a record
    std::unique_lock<std::mutex> lock(mu);
    bool seen = cv.wait_for(lock, 5s, [&] {
      for (const auto& r : records)
        if (r.episode_id() == req.episode_id()) return true;
      return false;
    });
    for (const auto& r : records)
      if (r.episode_id() == req.episode_id()) {
        EXPECT_EQ(r.task_skill(), rep->task_skill());
        EXPECT_EQ(r.helper_skills(), rep->helper_skills());
        EXPECT_EQ(r.fallback_used(), rep->fallback_used());
        EXPECT_EQ(r.reason(), rep->reason());
        EXPECT_EQ(r.learned_skills(), std::vector<std::string>{"close-steps@2"}) << "the record lists the learned skills applied";
      }
    lock.unlock();
    EXPECT_TRUE(seen) << "SkillRoute record published";
  }
  // an unknown task is refused with an error, without a model call
  const std::size_t before = server.requests();
  sm::RouteRequest bad;
  bad.task("dock-with-iss");
  auto rep = client.call(bad, 10s);
  ASSERT_TRUE(rep.has_value());
  EXPECT_NE(rep->error().find("unknown task 'dock-with-iss'"), std::string::npos);
  EXPECT_EQ(server.requests(), before);
}

// A routing model that does not answer is bounded by route_call_timeout_s, retries included, and
// the episode gets the task's declared skills (before, a stalled model held the gateway, and every
// episode behind it, for attempts x timeout).
TEST(SkillGatewayComponent, AModelThatDoesNotAnswerGetsTheDeclaredSkillsWithinTheBound) {
  using sm::test::completion;
  GatewayOnABus rig({{"model_timeout_s", "30"}, {"model_attempts", "4"}, {"route_call_timeout_s", "1.5"}});
  ASSERT_TRUE(rig.gw);
  auto& client = *rig.client;
  ASSERT_TRUE(client.wait_for_service(10s));
  rig.server.push({200, completion(R"({"primary_skill":"task-rendezvous","helper_skills":[],"reason":"late"})"), {}, 6.0});
  sm::RouteRequest req;
  req.episode_id("ep-stalled");
  req.task("rendezvous-hold-front");
  req.mode("standard");
  const auto t0 = std::chrono::steady_clock::now();
  auto rep = client.call(req, 15s);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(rep.has_value());
  EXPECT_TRUE(rep->fallback_used());
  EXPECT_EQ(rep->task_skill(), "task-rendezvous");
  EXPECT_NE(rep->reason().find("no answer within route_call_timeout_s"), std::string::npos) << rep->reason();
  EXPECT_LT(took, 4.0) << "bounded by route_call_timeout_s, not by the model's 30 s timeout";
}

// A warm episode that changes the served model (model_id) routes with the new id: the gateway
// rebuilds its client for every param of the one endpoint set. It listed five of them by hand and
// missed model_id, so the routing calls of later episodes still named the first episode's model.
TEST(SkillGatewayComponent, AWarmEpisodeThatChangesModelIdRoutesWithTheNewModel) {
  using sm::test::completion;
  GatewayOnABus rig({{"model_id", "served-a"}, {"model_attempts", "1"}});
  ASSERT_TRUE(rig.gw);
  auto& client = *rig.client;
  auto& server = rig.server;
  sm::bus::Client<sm::Command, sm::CommandAck> commands(*rig.agent, sm::topics::kCommandService);
  ASSERT_TRUE(client.wait_for_service(10s));
  ASSERT_TRUE(commands.wait_for_service(10s));
  const std::string reply = R"({"primary_skill":"task-rendezvous","helper_skills":[],"reason":"hold"})";
  auto route = [&](const std::string& episode) {
    server.push({200, completion(reply), {}, 0});
    const std::size_t before = server.requests();
    sm::RouteRequest req;
    req.episode_id(episode);
    req.task("rendezvous-hold-front");
    req.mode("standard");
    auto rep = client.call(req, 15s);
    EXPECT_TRUE(rep.has_value());
    EXPECT_EQ(server.requests(), before + 1);
    return server.requests() > before ? server.request(before).value("model", std::string()) : std::string();
  };
  EXPECT_EQ(route("ep-1"), "served-a");
  sm::Command begin;
  begin.target("skill_gateway");
  begin.name("begin_episode");
  begin.args_json(R"({"params": {"model_id": "served-b"}, "episode_id": "ep-2"})");
  auto ack = commands.call(begin, 10s);
  ASSERT_TRUE(ack.has_value());
  ASSERT_TRUE(ack->accepted()) << ack->message();
  EXPECT_EQ(route("ep-2"), "served-b") << "the second episode's routing call names its model";
}
