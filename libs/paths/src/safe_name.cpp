#include "spacemind/safe_name.hpp"

#include <cstdio>

namespace sm::paths {

namespace {
bool name_char(unsigned char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
}
// The name as an error message may show it: printable ASCII as is, anything else as \xNN, cut short.
std::string shown(std::string_view name) {
  std::string out;
  for (std::size_t i = 0; i < name.size() && i < 80; ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  if (name.size() > 80) out += "...";
  return out;
}
}  // namespace

std::string name_problem(std::string_view what, std::string_view name) {
  const std::string prefix = std::string(what.empty() ? "name" : what) + " '" + shown(name) + "' ";
  const char* rule = ": use 1-128 letters, digits, '.', '_' or '-', starting with a letter or a digit";
  if (name.empty()) return std::string(what.empty() ? "name" : what) + " is empty" + rule;
  if (name.size() > kMaxNameLength) return prefix + "is " + std::to_string(name.size()) + " characters long" + rule;
  for (unsigned char c : name)
    if (!name_char(c)) {
      const std::string which = c == '/'                ? "a '/'"
                                : c < 0x20 || c == 0x7f ? "a control character"
                                : c >= 0x80             ? "a non-ASCII byte"
                                                        : std::string("'") + static_cast<char>(c) + "'";
      return prefix + "has " + which + rule;
    }
  const unsigned char first = static_cast<unsigned char>(name.front());
  if (first == '.' || first == '-' || first == '_') return prefix + "starts with '" + static_cast<char>(first) + "'" + rule;
  return "";
}

}  // namespace sm::paths
