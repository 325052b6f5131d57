#include "spacemind/vlm/tool_calls.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>

#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::vlm {

namespace {

bool calls_from_json(const json& j, std::vector<ToolCall>& out) {
  if (j.is_array()) {
    bool any = false;
    for (const auto& e : j) any = calls_from_json(e, out) || any;
    return any;
  }
  if (!j.is_object()) return false;
  if (j.contains("function") && j["function"].is_object()) return calls_from_json(j["function"], out);
  if (!j.contains("name") || !j["name"].is_string()) return false;
  const json* args = j.contains("arguments") ? &j["arguments"] : j.contains("parameters") ? &j["parameters"] : nullptr;
  ToolCall c;
  c.name = j["name"].get<std::string>();
  if (!args)
    c.raw_arguments = "{}";
  else
    c.raw_arguments = args->is_string() ? args->get<std::string>() : args->dump();
  out.push_back(std::move(c));
  return true;
}

}  // namespace

std::vector<ToolCall> tool_calls_from_content(const std::string& content) {
  std::vector<ToolCall> out;
  if (content.find("<tool_call>") != std::string::npos) {
    for (std::size_t pos = 0; (pos = content.find("<tool_call>", pos)) != std::string::npos;) {
      std::size_t start = pos + 11;
      std::size_t end = content.find("</tool_call>", start);
      std::string body = content.substr(start, end == std::string::npos ? std::string::npos : end - start);
      if (auto j = extract_json_object(body)) calls_from_json(*j, out);
      pos = start;
    }
    if (!out.empty()) return out;
  }
  for (const auto& cand : json_candidates(content)) {
    auto j = parse_lenient(cand);
    if (j && calls_from_json(*j, out)) break;
  }
  int n = 0;
  for (auto& c : out) c.id = "content_call_" + std::to_string(++n);
  return out;
}

void check_tool_call(ToolCall& call, const json& tools) {
  call.problem.clear();
  const json* schema = nullptr;
  std::string names;
  if (tools.is_array())
    for (const auto& t : tools) {
      const json& f = t.contains("function") ? t["function"] : t;
      std::string n = f.value("name", "");
      names += (names.empty() ? "" : ", ") + n;
      if (n == call.name) schema = f.contains("parameters") ? &f["parameters"] : nullptr;
    }
  if (!schema) {
    call.problem = "unknown tool '" + call.name + "'; the available tools are: " + names;
    call.arguments = nullptr;
    return;
  }
  std::string raw = call.raw_arguments;
  while (!raw.empty() && std::isspace(static_cast<unsigned char>(raw.back()))) raw.pop_back();
  std::optional<json> args = raw.empty() ? std::optional<json>(json::object()) : parse_lenient(raw);
  if (args && args->is_string()) args = parse_lenient(args->get<std::string>());  // double-encoded
  if (!args || !args->is_object()) {
    call.problem = "the arguments of '" + call.name + "' are not a JSON object: " + raw.substr(0, 200);
    call.arguments = nullptr;
    return;
  }
  // safe coercion: a number written as a string where the schema asks for a number
  if (schema->contains("properties") && (*schema)["properties"].is_object())
    for (auto it = args->begin(); it != args->end(); ++it) {
      if (!(*schema)["properties"].contains(it.key()) || !it->is_string()) continue;
      const std::string type = (*schema)["properties"][it.key()].value("type", "");
      if (type != "number" && type != "integer") continue;
      std::string s = it->get<std::string>();
      if (!s.empty() && s[0] == '+') s.erase(0, 1);
      char* end = nullptr;
      double v = std::strtod(s.c_str(), &end);
      if (!s.empty() && end && *end == '\0' && std::isfinite(v)) {
        if (type == "integer" && v == std::floor(v))
          *it = static_cast<long long>(v);
        else if (type == "number")
          *it = v;
      }
    }
  json filled;
  std::string err = sm::tools::validate_arguments(*schema, *args, &filled);
  if (!err.empty()) {
    call.problem = call.name + ": " + err;
    call.arguments = *args;
    return;
  }
  call.arguments = filled;
}

}  // namespace sm::vlm
