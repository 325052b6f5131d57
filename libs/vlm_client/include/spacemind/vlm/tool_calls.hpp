// Tool calls as models write them: taken from `tool_calls`, or recovered from the content text, and
// checked against the request's tools (JSON Schema, safe coercions, defaults filled).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::vlm {

using nlohmann::json;

struct ToolCall {
  std::string id;
  std::string name;
  std::string raw_arguments;  // as the model wrote them
  json arguments;             // parsed, repaired where safe, defaults filled; null when unusable
  std::string problem;        // "" = valid against the tool's schema
};

// Tool calls recovered from content text: <tool_call>{...}</tool_call>, fenced or bare JSON of the
// form {"name": ..., "arguments": {...}} (or {"function": {...}}, or a list of them).
std::vector<ToolCall> tool_calls_from_content(const std::string& content);
// Parses and checks one call against the request's tools array; fills arguments/problem.
void check_tool_call(ToolCall& call, const json& tools);

}  // namespace sm::vlm
