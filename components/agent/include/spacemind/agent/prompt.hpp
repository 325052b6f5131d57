// What the decision model sees, as plain logic shared by the agent and `spacemind prompt`: the
// episode's fixed system prompt and tools, and the per-step user text (task, warnings, LiDAR block).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/lidar/summary.hpp"
#include "spacemind/skills/manifest.hpp"

namespace sm::agent {

using nlohmann::json;

// MCP tools/list entries -> OpenAI chat-completions tools array (type function, name, description,
// parameters = inputSchema).
json openai_tools(const json& mcp_tools);

// The LiDAR block appended to the task text when the tool profile asks for it (the one summary of
// libs/lidar); no scan, or one without returns, renders the "no point cloud" line.
std::string lidar_block(const std::optional<lidar::Summary>& s);

struct StepContext {
  std::string user_task;
  bool lidar_text = false;  // profile.passive_lidar_text
  std::optional<lidar::Summary> lidar;
  bool code_guidance = false;        // profile.code_guidance
  std::string sensing_warning_tool;  // non-empty: the model sensed too often
  int sensing_count = 0;
  double delta_v_budget = 0, delta_v_used = 0;  // control's ledger; budget 0 = off
  std::string delta_v_unit = "m";
};
std::string task_text(const StepContext& c);

// The fixed part of an episode's prompt for one role.
struct EpisodePrompt {
  std::string system;
  std::vector<std::string> skill_names;
  json tools;  // OpenAI format; empty array when the role gets none
};
EpisodePrompt episode_prompt(const skills::Manifest& m, const std::vector<skills::Skill>& catalogue, const std::string& mode,
                             const std::string& role, const std::vector<std::string>& routed_skills,
                             const std::vector<const skills::Skill*>& learned, const json& mcp_tools);

}  // namespace sm::agent
