#include "spacemind/tools/tool_registry.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <stdexcept>

#include "spacemind/paths.hpp"

namespace sm::tools {

ToolResult ToolResult::text(const std::string& t, json structured) {
  ToolResult r;
  r.content.push_back({{"type", "text"}, {"text", t}});
  r.structured = std::move(structured);
  return r;
}

ToolResult ToolResult::error(const std::string& t) {
  ToolResult r = text(t);
  r.is_error = true;
  return r;
}

ToolResult& ToolResult::add_image(const std::string& base64, const std::string& mime_type) {
  content.push_back({{"type", "image"}, {"data", base64}, {"mimeType", mime_type}});
  return *this;
}

json ToolResult::to_mcp() const {
  json j{{"content", content}, {"isError", is_error}};
  if (!structured.is_null()) j["structuredContent"] = structured;
  return j;
}

json ToolSpec::to_mcp() const {
  json j{{"name", name}, {"description", description}, {"inputSchema", input_schema}};
  if (!title.empty()) j["title"] = title;
  if (!output_schema.is_null()) j["outputSchema"] = output_schema;
  return j;
}

namespace {
std::string describe(const json& v) {
  std::string s = v.dump();
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}
bool type_matches(const std::string& type, const json& v) {
  if (type == "number") return v.is_number() && std::isfinite(v.get<double>());
  if (type == "integer")
    return v.is_number_integer() ||
           (v.is_number_float() && std::isfinite(v.get<double>()) && v.get<double>() == std::floor(v.get<double>()));
  if (type == "string") return v.is_string();
  if (type == "boolean") return v.is_boolean();
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  if (type == "null") return v.is_null();
  return false;
}
const char* article(const std::string& type) { return type == "integer" || type == "object" || type == "array" ? "an" : "a"; }
}  // namespace

std::string validate_arguments(const json& schema, const json& arguments, json* filled) {
  json args = arguments.is_null() ? json::object() : arguments;
  if (!args.is_object()) return "arguments must be a JSON object, got " + describe(arguments);
  const json props = schema.value("properties", json::object());
  for (const auto& name : schema.value("required", json::array())) {
    if (!args.contains(name.get<std::string>())) return "missing required argument '" + name.get<std::string>() + "'";
  }
  if (!schema.value("additionalProperties", true)) {
    for (auto it = args.begin(); it != args.end(); ++it)
      if (!props.contains(it.key())) {
        std::string known;
        for (auto p = props.begin(); p != props.end(); ++p) known += (known.empty() ? "" : ", ") + p.key();
        return "unknown argument '" + it.key() + "' (arguments: " + (known.empty() ? "none" : known) + ")";
      }
  }
  for (auto p = props.begin(); p != props.end(); ++p) {
    const std::string& name = p.key();
    const json& ps = p.value();
    if (!args.contains(name)) {
      if (ps.contains("default")) args[name] = ps["default"];
      continue;
    }
    const json& v = args[name];
    if (ps.contains("type")) {
      const std::string type = ps["type"].get<std::string>();
      if (!type_matches(type, v))
        return "argument '" + name + "' must be " + article(type) + " " + (type == "number" ? "finite number" : type) + ", got " +
               describe(v);
    }
    if (ps.contains("enum")) {
      bool ok = false;
      for (const auto& e : ps["enum"]) ok = ok || e == v;
      if (!ok) return "argument '" + name + "' must be one of " + ps["enum"].dump() + ", got " + describe(v);
    }
    if (v.is_number()) {
      const double x = v.get<double>();
      if (ps.contains("minimum") && x < ps["minimum"].get<double>())
        return "argument '" + name + "' must be >= " + ps["minimum"].dump() + ", got " + describe(v);
      if (ps.contains("maximum") && x > ps["maximum"].get<double>())
        return "argument '" + name + "' must be <= " + ps["maximum"].dump() + ", got " + describe(v);
    }
    if (v.is_string()) {
      const auto n = v.get_ref<const std::string&>().size();
      if (ps.contains("minLength") && n < ps["minLength"].get<std::size_t>())
        return "argument '" + name + "' must have at least " + ps["minLength"].dump() + " characters";
      if (ps.contains("maxLength") && n > ps["maxLength"].get<std::size_t>())
        return "argument '" + name + "' must have at most " + ps["maxLength"].dump() + " characters";
    }
  }
  if (filled) *filled = std::move(args);
  return {};
}

void ToolRegistry::add(ToolSpec spec) {
  const std::string name = spec.name;
  if (!spec.input_schema.is_object() || spec.input_schema.value("type", "") != "object")
    throw std::logic_error("tool " + name + ": inputSchema must be a JSON Schema of type object");
  if (!tools_.emplace(name, std::move(spec)).second) throw std::logic_error("tool declared twice: " + name);
}

const ToolSpec* ToolRegistry::find(const std::string& name) const {
  auto it = tools_.find(name);
  return it == tools_.end() ? nullptr : &it->second;
}

std::vector<std::string> ToolRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& kv : tools_) out.push_back(kv.first);
  return out;
}

ToolResult ToolRegistry::call(const std::string& name, const json& arguments) const {
  const ToolSpec* t = find(name);
  if (!t) return ToolResult::error("unknown tool '" + name + "'");
  json args;
  std::string err = validate_arguments(t->input_schema, arguments, &args);
  if (!err.empty()) return ToolResult::error(name + ": " + err);
  try {
    return t->handler(args);
  } catch (const std::exception& e) { return ToolResult::error(name + " failed: " + e.what()); }
}

bool ToolProfile::allows(const std::string& tool) const {
  for (const auto& t : allowed_tools)
    if (t == tool) return true;
  return false;
}

std::string default_tool_profiles_file() { return paths::config_file("tool_profiles.json"); }

ToolProfiles ToolProfiles::load(const std::string& path, const std::vector<std::string>& known_tools) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open tool profile file " + path);
  json doc = json::parse(in, nullptr, false);
  if (doc.is_discarded()) throw std::runtime_error(path + ": not valid JSON");
  if (!doc.contains("profiles") || !doc["profiles"].is_object())
    throw std::runtime_error(path + ": needs an object \"profiles\": {\"<name>\": {...}}");
  const std::set<std::string> known(known_tools.begin(), known_tools.end());
  ToolProfiles out;
  for (auto it = doc["profiles"].begin(); it != doc["profiles"].end(); ++it) {
    const std::string where = path + ": profile '" + it.key() + "'";
    const json& p = it.value();
    if (!p.is_object() || !p.contains("allowed_tools") || !p["allowed_tools"].is_array())
      throw std::runtime_error(where + " needs \"allowed_tools\": [\"set_position\", ...]");
    if (!p.contains("passive_lidar_text") || !p["passive_lidar_text"].is_boolean())
      throw std::runtime_error(where + " needs \"passive_lidar_text\": true or false (stated, never inferred from the name)");
    ToolProfile tp;
    tp.name = it.key();
    tp.description = p.value("description", "");
    tp.intended_use = p.value("intended_use", "");
    tp.passive_lidar_text = p["passive_lidar_text"].get<bool>();
    tp.code_guidance = p.value("code_guidance", false);
    for (const auto& t : p["allowed_tools"]) {
      if (!t.is_string()) throw std::runtime_error(where + ": allowed_tools must hold tool names");
      const std::string name = t.get<std::string>();
      if (!known.empty() && !known.count(name)) throw std::runtime_error(where + ": unknown tool '" + name + "'");
      tp.allowed_tools.push_back(name);
    }
    if (tp.code_guidance && !tp.allows("execute_code"))
      throw std::runtime_error(where + ": code_guidance needs execute_code in allowed_tools");
    out.profiles_.push_back(std::move(tp));
  }
  out.default_ = doc.value("default_profile", "");
  if (!out.find(out.default_)) throw std::runtime_error(path + ": default_profile '" + out.default_ + "' is not a profile");
  return out;
}

const ToolProfile* ToolProfiles::find(const std::string& name) const {
  for (const auto& p : profiles_)
    if (p.name == name) return &p;
  return nullptr;
}

std::vector<std::string> ToolProfiles::names() const {
  std::vector<std::string> out;
  for (const auto& p : profiles_) out.push_back(p.name);
  return out;
}

std::vector<const ToolSpec*> ToolProfiles::visible(const ToolRegistry& registry, const ToolProfile& profile) const {
  std::vector<const ToolSpec*> out;
  for (const auto& n : registry.names())
    if (profile.allows(n)) out.push_back(registry.find(n));
  return out;
}

std::string not_allowed_message(const std::string& tool, const ToolProfile& profile) {
  std::string allowed;
  for (const auto& t : profile.allowed_tools) allowed += (allowed.empty() ? "" : ", ") + t;
  return "Tool '" + tool + "' is not allowed by tool profile '" + profile.name + "'. Allowed: " + allowed + ".";
}

bool json_nested_deeper_than(const std::string& text, int limit) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) return true;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return false;
}

}  // namespace sm::tools
