// Tool-call recovery from model content and argument repair (libs/vlm_client): the reply text a
// model writes, through every helper the client applies to it, and each recovered call checked
// against a real request's tools (the navigation tools' schemas).
#include <cstddef>
#include <cstdint>
#include <string>

#include "spacemind/vlm/json_text.hpp"
#include "spacemind/vlm/tool_calls.hpp"

using nlohmann::json;

namespace {

const json& tools() {
  static const json t = json::parse(R"([
    {"type": "function", "function": {"name": "set_position", "description": "move",
      "parameters": {"type": "object", "additionalProperties": false, "required": ["dx", "dy", "dz"],
        "properties": {"dx": {"type": "number", "minimum": -10, "maximum": 10},
                       "dy": {"type": "number", "minimum": -10, "maximum": 10},
                       "dz": {"type": "number", "minimum": -10, "maximum": 10}}}}},
    {"type": "function", "function": {"name": "set_attitude", "description": "turn",
      "parameters": {"type": "object", "properties": {"dpitch": {"type": "number", "default": 0},
        "droll": {"type": "number", "default": 0}, "dyaw": {"type": "number", "default": 0}}}}},
    {"type": "function", "function": {"name": "image_zoom", "description": "zoom",
      "parameters": {"type": "object", "properties": {"scale": {"type": "number", "minimum": 1, "maximum": 8, "default": 2},
        "mode": {"type": "string", "enum": ["center", "target"]}, "steps": {"type": "integer", "minimum": 1}}}}},
    {"type": "function", "function": {"name": "terminate_navigation", "description": "stop",
      "parameters": {"type": "object", "required": ["reason"],
        "properties": {"reason": {"type": "string", "minLength": 1, "maxLength": 500}, "success": {"type": "boolean"}}}}}
  ])");
  return t;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  (void)sm::vlm::repair_json_text(text);
  (void)sm::vlm::parse_lenient(text);
  (void)sm::vlm::json_candidates(text);
  (void)sm::vlm::extract_json_object(text);
  for (auto& call : sm::vlm::tool_calls_from_content(text)) sm::vlm::check_tool_call(call, tools());
  // The same text as the arguments string of a tool_calls entry (what check_tool_call repairs).
  sm::vlm::ToolCall direct;
  direct.id = "call_0";
  direct.name = size > 0 && (data[0] & 1) ? "set_position" : "image_zoom";
  direct.raw_arguments = text;
  sm::vlm::check_tool_call(direct, tools());
  if (direct.problem.empty() && !direct.arguments.is_object()) __builtin_trap();  // valid means an object
  return 0;
}
