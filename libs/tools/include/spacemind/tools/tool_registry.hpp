// Tools as the model sees them: each tool declared once (name, guidance text, JSON Schema for its
// input, optional output schema) beside its handler; results in MCP CallToolResult form; arguments
// validated against the schema before any handler runs; tool profiles deciding what is visible.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::tools {

using nlohmann::json;

struct ToolResult {
  json content = json::array();  // MCP content items: {"type":"text","text":...} / {"type":"image","data","mimeType"}
  json structured;               // structuredContent (null when none)
  bool is_error = false;

  static ToolResult text(const std::string& text, json structured = nullptr);
  static ToolResult error(const std::string& text);
  ToolResult& add_image(const std::string& base64, const std::string& mime_type);
  json to_mcp() const;  // {"content": [...], "structuredContent": {...}, "isError": bool}
};

using ToolHandler = std::function<ToolResult(const json& arguments)>;

struct ToolSpec {
  std::string name;
  std::string title;
  std::string description;  // operational guidance the model reads: frames, signs, units, examples
  json input_schema;        // JSON Schema (object)
  json output_schema;       // null when the tool has no structured output
  ToolHandler handler;
  json to_mcp() const;  // the tools/list entry
};

// Checks arguments against a JSON Schema subset (type, properties, required, additionalProperties,
// minimum, maximum, enum, minLength, maxLength). Returns "" or a message naming the argument, e.g.
// "argument 'dx' must be a number, got \"far\"". Defaults from the schema are filled into *filled.
std::string validate_arguments(const json& schema, const json& arguments, json* filled);

// Whether a JSON text nests arrays and objects deeper than limit (brackets inside strings do not
// count). A json value copies, prints and frees itself recursively, one stack frame per level: text
// from outside (an MCP message, a model's reply) is checked with this before it is parsed.
bool json_nested_deeper_than(const std::string& text, int limit);

class ToolRegistry {
 public:
  void add(ToolSpec spec);  // throws std::logic_error on a duplicate name
  const ToolSpec* find(const std::string& name) const;
  std::vector<std::string> names() const;
  // Validates, then runs the handler; a handler exception becomes an isError result.
  ToolResult call(const std::string& name, const json& arguments) const;

 private:
  std::map<std::string, ToolSpec> tools_;
};

struct ToolProfile {
  std::string name;
  std::string description;
  std::string intended_use;
  std::vector<std::string> allowed_tools;
  bool passive_lidar_text = false;  // the agent adds the LiDAR summary to each observation
  bool code_guidance = false;       // the agent adds the execute_code guidance to the task text
  bool allows(const std::string& tool) const;
};

class ToolProfiles {
 public:
  // Loads config/tool_profiles.json. Errors name the file, the profile and the fix; unknown tool
  // names are errors when known_tools is not empty.
  static ToolProfiles load(const std::string& path, const std::vector<std::string>& known_tools);
  const ToolProfile* find(const std::string& name) const;
  const std::string& default_profile() const { return default_; }
  std::vector<std::string> names() const;
  // registry ∩ whitelist, in registry order.
  std::vector<const ToolSpec*> visible(const ToolRegistry& registry, const ToolProfile& profile) const;

 private:
  std::vector<ToolProfile> profiles_;
  std::string default_;
};

std::string default_tool_profiles_file();

// Refusal text for a call outside the profile (the model reads it).
std::string not_allowed_message(const std::string& tool, const ToolProfile& profile);

}  // namespace sm::tools
