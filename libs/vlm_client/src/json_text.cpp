#include "spacemind/vlm/json_text.hpp"

#include "spacemind/tools/tool_registry.hpp"

#include <cctype>

namespace sm::vlm {

namespace {

bool is_word_at(const std::string& s, std::size_t i, const char* w) {
  std::size_t n = std::char_traits<char>::length(w);
  if (s.compare(i, n, w) != 0) return false;
  if (i > 0 && (std::isalnum(static_cast<unsigned char>(s[i - 1])) || s[i - 1] == '_')) return false;
  if (i + n < s.size() && (std::isalnum(static_cast<unsigned char>(s[i + n])) || s[i + n] == '_')) return false;
  return true;
}

}  // namespace

std::string repair_json_text(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  bool in_str = false, single = false, escape = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    if (in_str) {
      if (escape) {
        escape = false;
        // \' is not a JSON escape; inside a single-quoted string it means a plain quote
        if (c == '\'' && single) {
          out.back() = '\'';
          continue;
        }
        out += c;
        continue;
      }
      if (c == '\\') {
        escape = true;
        out += c;
        continue;
      }
      if (single && c == '"') {
        out += "\\\"";
        continue;
      }
      if ((single && c == '\'') || (!single && c == '"')) {
        in_str = false;
        out += '"';
        continue;
      }
      out += c;
      continue;
    }
    if (c == '"' || c == '\'') {
      in_str = true;
      single = (c == '\'');
      out += '"';
      continue;
    }
    if (c == '+' && i + 1 < s.size() && (std::isdigit(static_cast<unsigned char>(s[i + 1])) || s[i + 1] == '.')) {
      // only where a value starts: after ':' '[' ',' or whitespace following them
      std::size_t j = out.size();
      while (j > 0 && std::isspace(static_cast<unsigned char>(out[j - 1]))) --j;
      if (j > 0 && (out[j - 1] == ':' || out[j - 1] == '[' || out[j - 1] == ',')) continue;
    }
    if (c == ',') {
      std::size_t j = i + 1;
      while (j < s.size() && std::isspace(static_cast<unsigned char>(s[j]))) ++j;
      if (j < s.size() && (s[j] == '}' || s[j] == ']')) continue;
    }
    if (is_word_at(s, i, "True")) {
      out += "true";
      i += 3;
      continue;
    }
    if (is_word_at(s, i, "False")) {
      out += "false";
      i += 4;
      continue;
    }
    if (is_word_at(s, i, "None")) {
      out += "null";
      i += 3;
      continue;
    }
    out += c;
  }
  return out;
}

std::optional<json> parse_lenient(const std::string& text) {
  if (tools::json_nested_deeper_than(text, kMaxJsonDepth)) return std::nullopt;  // json recurses per level
  json j = json::parse(text, nullptr, false);
  if (!j.is_discarded()) return j;
  j = json::parse(repair_json_text(text), nullptr, false);
  if (!j.is_discarded()) return j;
  return std::nullopt;
}

std::vector<std::string> json_candidates(const std::string& text) {
  std::vector<std::string> out;
  out.push_back(text);
  // fenced blocks
  for (std::size_t pos = 0; (pos = text.find("```", pos)) != std::string::npos;) {
    std::size_t start = text.find('\n', pos);
    if (start == std::string::npos) break;
    std::size_t end = text.find("```", start);
    if (end == std::string::npos) break;
    out.push_back(text.substr(start + 1, end - start - 1));
    pos = end + 3;
  }
  // <tool_call> tags
  for (std::size_t pos = 0; (pos = text.find("<tool_call>", pos)) != std::string::npos;) {
    std::size_t start = pos + 11;
    std::size_t end = text.find("</tool_call>", start);
    out.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    pos = start;
  }
  // balanced top-level objects (string-aware); an opening brace that never closes (truncated text)
  // does not hide the objects after it: scanning restarts just past it
  for (std::size_t start = 0; start < text.size();) {
    int depth = 0;
    bool in_str = false, escape = false;
    char quote = 0;
    std::size_t open = std::string::npos;
    for (std::size_t i = start; i < text.size(); ++i) {
      char c = text[i];
      if (in_str) {
        if (escape)
          escape = false;
        else if (c == '\\')
          escape = true;
        else if (c == quote)
          in_str = false;
        continue;
      }
      if (depth > 0 && (c == '"' || c == '\'')) {
        in_str = true;
        quote = c;
        continue;
      }
      if (c == '{') {
        if (depth++ == 0) open = i;
      } else if (c == '}' && depth > 0) {
        if (--depth == 0) out.push_back(text.substr(open, i - open + 1));
      }
    }
    if (depth == 0 || open == std::string::npos) break;
    start = open + 1;
  }
  std::size_t first = text.find('{'), last = text.rfind('}');
  if (first != std::string::npos && last != std::string::npos && last > first) out.push_back(text.substr(first, last - first + 1));
  return out;
}

std::optional<json> extract_json_object(const std::string& text) {
  for (const auto& c : json_candidates(text)) {
    auto j = parse_lenient(c);
    if (j && j->is_object()) return j;
  }
  return std::nullopt;
}

}  // namespace sm::vlm
