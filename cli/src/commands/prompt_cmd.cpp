// `spacemind prompt --task T [--mode M] [--role R] [--tool-profile P] [--skills a,b] [--domain N]`
// The tool descriptions come from the tool registry itself: the tool-serving components are hosted
// in this process on a private loopback domain and asked for tools/list through tools.Tools, the
// same path the agent takes.
#include "prompt_cmd.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "spacemind/agent/prompt.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/skill_gateway/router.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"

namespace sm::cli {

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= s.size()) {
    std::size_t e = s.find(sep, pos);
    if (e == std::string::npos) e = s.size();
    if (e > pos) out.push_back(s.substr(pos, e - pos));
    pos = e + 1;
  }
  return out;
}

}  // namespace

int cmd_prompt(const Parsed& o) {
  const std::string task = o.get("task", "rendezvous-hold-front");
  const std::string mode = o.get("mode", "standard");
  const std::string role = o.get("role", mode == "prospective" ? "planner" : "main");
  try {
    auto catalogue = skills::load_catalogue(split(o.get("skills-dirs", paths::skills_dir()), ':'));
    auto profiles = tools::ToolProfiles::load(tools::default_tool_profiles_file(), {});
    auto manifest = skills::load_manifest(o.get("manifest", skills::default_manifest_file()), catalogue, profiles.names());
    auto t = manifest.tasks.find(task);
    if (t == manifest.tasks.end()) {
      std::string names;
      for (const auto& [n, _] : manifest.tasks) names += " " + n;
      std::fprintf(stderr, "spacemind prompt: unknown task '%s' (tasks:%s)\n", task.c_str(), names.c_str());
      return 2;
    }
    if (!manifest.modes.count(mode) || !manifest.modes.at(mode).count(role)) {
      std::fprintf(stderr, "spacemind prompt: mode '%s' has no role '%s' (standard/react: main; prospective: planner, selector)\n",
                   mode.c_str(), role.c_str());
      return 2;
    }
    const std::string profile_name = o.get("tool-profile", t->second.default_tool_profile);
    const tools::ToolProfile* profile = profiles.find(profile_name);
    if (!profile) {
      std::fprintf(stderr, "spacemind prompt: unknown tool profile '%s'\n", profile_name.c_str());
      return 2;
    }

    skills::Router router(manifest, catalogue);
    skills::RouteInput in{task, t->second.user_task, mode, profile_name, profile->allowed_tools};
    skills::RouteDecision route;
    std::string route_note;
    if (o.has("skills")) {
      auto chosen = split(o.get("skills", ""), ',');
      std::vector<std::string> helpers(chosen.size() > 1 ? chosen.begin() + 1 : chosen.end(), chosen.end());
      std::string why = chosen.empty() ? "no skills given" : router.check_selection(in, chosen[0], helpers);
      if (!why.empty()) {
        std::fprintf(stderr, "spacemind prompt: --skills rejected by the gateway's rules: %s\n", why.c_str());
        return 2;
      }
      route.primary = chosen[0];
      route.helpers = helpers;
      route_note = "given with --skills";
    } else {
      route = router.fallback(in, "declared");
      route_note = "the task's declared skills; at run time the skill gateway routes";
    }

    // host the tool layer privately and ask it, as the agent does
    if (!std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE"))
      ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", (paths::profiles_dir() + "/fastdds_loopback.xml").c_str(), 1);
    const int domain = static_cast<int>(o.integer("domain", 150 + ::getpid() % 80));
    bus::Participant participant({domain, "spacemind-prompt", ""});
    std::vector<std::unique_ptr<Component>> hosted;
    auto host = [&](const std::string& type, const std::string& name, const std::map<std::string, std::string>& params) {
      const auto* entry = Registry::instance().find(type);
      if (!entry) throw std::runtime_error("no component type " + type);
      Params p(entry->info.params);
      auto errors = p.load(params);
      if (!errors.empty()) throw std::runtime_error(type + ": " + errors.front());
      auto c = entry->factory(Context{&participant, name, "prompt", std::move(p), {}});
      c->start();
      if (!c->configure() || !c->activate()) throw std::runtime_error(type + " did not start");
      hosted.push_back(std::move(c));
    };
    host("perception.Perception", "perception", {});
    host("control.Control", "control", {});
    host("knowledge.Knowledge", "knowledge", {{"satellite", o.get("satellite", "CAPSTONE")}});
    host("tools.Tools", "tools", {{"tool_profile", profile_name}});
    bus::Client<::sm::ToolRequest, ::sm::ToolReply> client(participant, topics::kToolService);
    nlohmann::json mcp_tools = nlohmann::json::array();
    if (client.wait_for_service(bus::Millis(5000))) {
      ::sm::ToolRequest req;
      req.mcp_json(R"({"method":"tools/list"})");
      if (auto rep = client.call(req, bus::Millis(10000))) {
        auto body = nlohmann::json::parse(rep->mcp_json(), nullptr, false);
        if (!body.is_discarded() && body.contains("tools")) mcp_tools = body["tools"];
      }
    }
    for (auto& c : hosted) c->stop();
    if (mcp_tools.empty()) {
      std::fprintf(stderr, "spacemind prompt: the tool layer did not answer tools/list\n");
      return 1;
    }

    agent::EpisodePrompt ep = agent::episode_prompt(manifest, catalogue, mode, role, route.selected(), {}, mcp_tools);
    agent::StepContext step;
    step.user_task = t->second.user_task;
    step.lidar_text = profile->passive_lidar_text && role == "main";
    step.code_guidance = profile->code_guidance;
    lidar::Summary example;
    example.points = 2048;
    example.nearest_m = 9.871;
    example.centre = {10.512, 0, 0};
    example.min = {9.871, -0.612, -0.598};
    example.max = {11.204, 0.615, 0.603};
    step.lidar = example;
    std::string names;
    for (const auto& n : ep.skill_names) names += (names.empty() ? "" : ", ") + n;
    std::printf("# SpaceMind prompt: task %s, mode %s, role %s, tool profile %s\n", task.c_str(), mode.c_str(), role.c_str(),
                profile_name.c_str());
    std::printf("# skills: %s (%s)\n", names.c_str(), route_note.c_str());
    std::printf("# The system message and the tools are fixed for the whole episode; the user message is rebuilt each step.\n\n");
    std::printf("===== SYSTEM MESSAGE (%zu bytes) =====\n%s\n", ep.system.size(), ep.system.c_str());
    if (ep.tools.empty())
      std::printf("===== TOOLS: none (this role answers in JSON text) =====\n\n");
    else
      std::printf("===== TOOLS (%zu, OpenAI function format) =====\n%s\n\n", ep.tools.size(), ep.tools.dump(2).c_str());
    std::printf("===== USER MESSAGE (per step; the LiDAR numbers are an example) =====\n");
    std::printf("[text] the memory context of earlier steps, when there is one\n");
    std::printf("[text] %s\n", agent::task_text(step).c_str());
    std::printf("[image] the latest camera frame, PNG data URL, longest side at most 640 px\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "spacemind prompt: %s\n", e.what());
    return 2;
  }
}

}  // namespace sm::cli
