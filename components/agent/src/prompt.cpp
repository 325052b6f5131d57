#include "spacemind/agent/prompt.hpp"

#include <cmath>
#include <cstdio>

namespace sm::agent {

json openai_tools(const json& mcp_tools) {
  json out = json::array();
  if (!mcp_tools.is_array()) return out;
  for (const auto& t : mcp_tools) {
    if (!t.is_object() || !t.contains("name")) continue;
    json fn = {{"name", t["name"]},
               {"description", t.value("description", "")},
               {"parameters", t.contains("inputSchema") ? t["inputSchema"] : json({{"type", "object"}, {"properties", json::object()}})}};
    out.push_back({{"type", "function"}, {"function", fn}});
  }
  return out;
}

std::string lidar_block(const std::optional<lidar::Summary>& s) { return lidar::text(s ? *s : lidar::Summary{}, lidar::TextForm::Passive); }

std::string task_text(const StepContext& c) {
  std::string t = c.user_task;
  if (!c.sensing_warning_tool.empty())
    t += "\n\nWARNING: you have called " + c.sensing_warning_tool + " " + std::to_string(c.sensing_count) +
         " times in a row; its measurement is confirmed. You MUST move (set_position or set_attitude) or terminate now; "
         "do not sense again until you have moved.";
  if (c.delta_v_budget > 0) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "\n\n[Constraint] Delta-v budget %.2f %s, used %.2f %s, remaining %.2f %s. The mission fails once it is "
                  "exhausted: move efficiently.",
                  c.delta_v_budget, c.delta_v_unit.c_str(), c.delta_v_used, c.delta_v_unit.c_str(),
                  std::max(0.0, c.delta_v_budget - c.delta_v_used), c.delta_v_unit.c_str());
    t += buf;
  }
  if (c.code_guidance)
    t += "\n\nexecute_code runs a short Lua script (no files, no network, bounded time) for geometry: use it to compute "
         "step sizes or angles from the numbers you have, then act on the result.";
  if (c.lidar_text) t += "\n\n" + lidar_block(c.lidar);
  return t;
}

EpisodePrompt episode_prompt(const skills::Manifest& m, const std::vector<skills::Skill>& catalogue, const std::string& mode,
                             const std::string& role, const std::vector<std::string>& routed_skills,
                             const std::vector<const skills::Skill*>& learned, const json& mcp_tools) {
  EpisodePrompt p;
  auto skills = skills::prompt_skills(m, catalogue, mode, role, routed_skills, learned);
  for (const auto* s : skills) p.skill_names.push_back(s->name);
  p.system = skills::assemble_system_prompt(skills);
  // the prospective planner and selector answer in JSON text: no tools are passed to them
  p.tools = (role == "main") ? openai_tools(mcp_tools) : json::array();
  return p;
}

}  // namespace sm::agent
