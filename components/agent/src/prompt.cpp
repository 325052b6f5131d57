#include "prompt.hpp"

#include <cmath>
#include <cstdio>

namespace sm::agent {

json openai_tools(const json& mcp_tools) {
  json out = json::array();
  if (!mcp_tools.is_array()) return out;
  for (const auto& t : mcp_tools) {
    if (!t.is_object() || !t.contains("name")) continue;
    json fn = {{"name", t["name"]}, {"description", t.value("description", "")},
               {"parameters", t.contains("inputSchema") ? t["inputSchema"] : json({{"type", "object"}, {"properties", json::object()}})}};
    out.push_back({{"type", "function"}, {"function", fn}});
  }
  return out;
}

std::string lidar_block(const LidarSummary& s) {
  if (s.read_error) return "[Sensor] LiDAR: Read error.";
  if (s.points == 0 || !s.nearest_m) return "[Sensor] LiDAR: No point cloud. Target may be out of FOV or range.";
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "[Sensor] LiDAR: %zu points | nearest surface distance=%.3fm | center x=%.3f, y=%.3f, z=%.3fm | "
                "min x=%.3f, y=%.3f, z=%.3fm | max x=%.3f, y=%.3f, z=%.3fm",
                s.points, *s.nearest_m, s.center[0], s.center[1], s.center[2], s.min[0], s.min[1], s.min[2], s.max[0], s.max[1], s.max[2]);
  return buf;
}

LidarSummary summarize_lidar(const float* xyz, std::size_t floats) {
  LidarSummary s;
  double sum[3] = {0, 0, 0};
  for (std::size_t i = 0; i + 2 < floats; i += 3) {
    const double p[3] = {xyz[i], xyz[i + 1], xyz[i + 2]};
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    if (n == 0) continue;
    for (int k = 0; k < 3; ++k) {
      if (s.points == 0 || p[k] < s.min[k]) s.min[k] = p[k];
      if (s.points == 0 || p[k] > s.max[k]) s.max[k] = p[k];
      sum[k] += p[k];
    }
    if (!s.nearest_m || n < *s.nearest_m) s.nearest_m = n;
    ++s.points;
  }
  for (int k = 0; k < 3; ++k) s.center[k] = s.points ? sum[k] / s.points : 0;
  return s;
}

std::string task_text(const StepContext& c) {
  std::string t = c.user_task;
  if (!c.sensing_warning_tool.empty())
    t += "\n\nWARNING: you have called " + c.sensing_warning_tool + " " + std::to_string(c.sensing_count) +
         " times in a row; its measurement is confirmed. You MUST move (set_position or set_attitude) or terminate now; "
         "do not sense again until you have moved.";
  if (c.delta_v_budget_m > 0) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "\n\n[Constraint] Translation budget %.2f m, used %.2f m, remaining %.2f m. The mission fails once it is "
                  "exhausted: move efficiently.",
                  c.delta_v_budget_m, c.delta_v_used_m, std::max(0.0, c.delta_v_budget_m - c.delta_v_used_m));
    t += buf;
  }
  if (c.code_guidance)
    t += "\n\nexecute_code runs a short Lua script (no files, no network, bounded time) for geometry: use it to compute "
         "step sizes or angles from the numbers you have, then act on the result.";
  if (c.lidar_text) t += "\n\n" + lidar_block(c.lidar);
  return t;
}

EpisodePrompt episode_prompt(const skills::Manifest& m, const std::vector<skills::Skill>& catalogue, const std::string& mode,
                             const std::string& role, const skills::RouteDecision& route,
                             const std::vector<const skills::Skill*>& learned, const json& mcp_tools) {
  EpisodePrompt p;
  auto skills = skills::prompt_skills(m, catalogue, mode, role, route.selected(), learned);
  for (const auto* s : skills) p.skill_names.push_back(s->name);
  p.system = skills::assemble_system_prompt(skills);
  // the prospective planner and selector answer in JSON text: no tools are passed to them
  p.tools = (role == "main") ? openai_tools(mcp_tools) : json::array();
  return p;
}

}  // namespace sm::agent
