// What the decision model sees, as plain logic shared by the agent and `spacemind prompt`: the
// episode's fixed system prompt and tools, and the per-step user text (task, warnings, LiDAR block).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "manifest.hpp"
#include "router.hpp"
#include "tool_registry.hpp"

namespace sm::agent {

using nlohmann::json;

// MCP tools/list entries -> OpenAI chat-completions tools array (type function, name, description,
// parameters = inputSchema).
json openai_tools(const json& mcp_tools);

// The LiDAR summary appended to the task text when the tool profile asks for it. nullopt range
// renders the "no point cloud" line.
struct LidarSummary {
  std::size_t points = 0;
  std::optional<double> nearest_m;
  double center[3] = {0, 0, 0}, min[3] = {0, 0, 0}, max[3] = {0, 0, 0};
  bool read_error = false;
};
std::string lidar_block(const LidarSummary& s);
// Summary of a flat xyz point list (camera frame, m): finite, non-zero points only; nearest = the
// smallest Euclidean norm (the same measure the referee uses).
LidarSummary summarize_lidar(const float* xyz, std::size_t floats);

struct StepContext {
  std::string user_task;
  bool lidar_text = false;  // profile.passive_lidar_text
  LidarSummary lidar;
  bool code_guidance = false;                  // profile.code_guidance
  std::string sensing_warning_tool;            // non-empty: the model sensed too often
  int sensing_count = 0;
  double delta_v_budget_m = 0, delta_v_used_m = 0;  // budget 0 = off
};
std::string task_text(const StepContext& c);

// The fixed part of an episode's prompt for one role.
struct EpisodePrompt {
  std::string system;
  std::vector<std::string> skill_names;
  json tools;  // OpenAI format; empty array when the role gets none
};
EpisodePrompt episode_prompt(const skills::Manifest& m, const std::vector<skills::Skill>& catalogue, const std::string& mode,
                             const std::string& role, const skills::RouteDecision& route,
                             const std::vector<const skills::Skill*>& learned, const json& mcp_tools);

}  // namespace sm::agent
