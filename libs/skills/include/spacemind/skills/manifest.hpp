// The manifest (config/manifest.json): tasks, modes and their mode skills, the gateway's always-on
// skills, candidates, fallback and helper limit. Validated against the skill catalogue and the tool
// profiles when loaded; every problem is reported at once, naming the entry.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "spacemind/skills/skill.hpp"

namespace sm::skills {

// The evaluation profile of an inspection: the episode ends with a structured report, scored by
// the referee (reference-spec: the model-judge profile).
inline constexpr const char* kInspectionProfile = "inspection_diagnosis_model_score";

struct TaskSpec {
  std::string name, task_family, evaluation_profile, default_tool_profile, user_task;
  std::vector<std::string> fallback_skills;                 // first = task skill, rest = helpers
  std::string skill_gateway;                                // a named gateway of skill_gateways (the lab's); empty: the main one
  double distance_band_min_m = 0, distance_band_max_m = 0;  // the task's own distance band (lab: ~1 m); 0: the profile's
};

// A gateway of its own for a family of tasks (the lab's: its own candidates and fallback).
struct GatewaySpec {
  std::vector<std::string> candidates;
  std::string fallback_skill;
};

struct Manifest {
  std::map<std::string, TaskSpec> tasks;
  std::map<std::string, std::map<std::string, std::vector<std::string>>> modes;  // mode -> role -> skills
  std::string free_task_tool_profile;
  std::vector<std::string> always_on, candidates;
  std::string fallback_skill;
  int max_helper_skills = 2;
  std::map<std::string, GatewaySpec> gateways;  // skill_gateways: name -> its candidates and fallback
  // The candidates and fallback of a task's gateway (the main one for a free task or no skill_gateway).
  const std::vector<std::string>& candidates_for(const std::string& task) const;
  const std::string& fallback_for(const std::string& task) const;
};

class ManifestError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws ManifestError listing every problem (one per line).
Manifest load_manifest(const std::string& path, const std::vector<Skill>& catalogue, const std::vector<std::string>& tool_profiles);
std::string default_manifest_file();

// The prompt's structure is the skill blocks' delimiter lines ("===== BEGIN SKILL n =====" and
// "===== END SKILL n =====") and the chat roles, which travel as separate JSON messages. Text that
// did not come from our own code (a learned skill the model wrote, tool results, memory, knowledge)
// goes through this before it is placed in a prompt: every run of five or more '=' becomes "====",
// so no text can close or open a skill block, and "<|" (how Qwen's, Llama's and most chat templates
// spell their role tokens, e.g. <|im_start|>system) becomes "< |", so it stays text when a server
// renders the template. Escaped, not refused: the rest of the text still reaches the model.
std::string neutralise_prompt_markers(std::string text);

// The system prompt for one role: always-on, then routed task and helpers, then mode skills, then
// learned skills; duplicates dropped, order kept; each in a delimited block. Byte-identical for the
// same inputs (it is built once per episode so prefix caching works). Every skill's text (base or
// learned) goes through neutralise_prompt_markers: only the delimiters written here are delimiters.
std::string assemble_system_prompt(const std::vector<const Skill*>& skills);
// The compact prompt form of a learned skill: Intent, Trigger (or trigger_condition), Rule, Constraints.
std::string compact_learned(const Skill& skill);
std::vector<const Skill*> prompt_skills(const Manifest& m, const std::vector<Skill>& catalogue, const std::string& mode,
                                        const std::string& role, const std::vector<std::string>& routed,
                                        const std::vector<const Skill*>& learned);

}  // namespace sm::skills
