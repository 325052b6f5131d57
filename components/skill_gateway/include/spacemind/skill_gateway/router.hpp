// Skill routing, as plain logic: the routing prompt (system text and the JSON user message) and
// the validation of the model's answer. The gateway component makes the one model call between
// the two. Anything the rules reject ends in the task's declared skills (the fallback).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/skills/manifest.hpp"

namespace sm::skills {

struct RouteInput {
  std::string task_name;  // manifest task; empty = free task
  std::string user_task;  // the text the agent will fly
  std::string mode;       // standard | react | prospective
  std::string tool_profile;
  std::vector<std::string> visible_tools;  // sorted
};

struct RouteDecision {
  std::string primary;               // the task skill
  std::vector<std::string> helpers;  // helper skills
  std::vector<std::string> mode_skills;
  std::string reason;
  bool fallback_used = false;
  int candidate_count = 0;
  std::string raw_response;
  std::vector<std::string> selected() const;  // primary, then helpers
};

class Router {
 public:
  Router(const Manifest& manifest, const std::vector<Skill>& catalogue) : manifest_(manifest), catalogue_(catalogue) {}

  std::string system_prompt() const;
  nlohmann::json user_message(const RouteInput& in) const;  // sent pretty-printed (indent 2)
  nlohmann::json reply_schema() const;                      // for response_format
  // reply = the model's text; nullopt when the call failed (failure says why).
  RouteDecision decide(const RouteInput& in, const std::optional<std::string>& reply, const std::string& failure = "") const;
  // Why a selection is invalid ("" when valid).
  std::string check_selection(const RouteInput& in, const std::string& primary, const std::vector<std::string>& helpers) const;
  RouteDecision fallback(const RouteInput& in, const std::string& reason) const;

 private:
  const Skill* candidate(const RouteInput& in, const std::string& name) const;  // of the task's gateway
  std::vector<std::string> mode_skills(const std::string& mode) const;

  const Manifest& manifest_;
  const std::vector<Skill>& catalogue_;
};

// Tools named in a skill's allowed-tools (space or comma separated).
std::vector<std::string> allowed_tools_of(const Skill& skill);

}  // namespace sm::skills
