// The one rule for a name that becomes a single file or folder name under a folder the program
// owns: an episode id (runs/<id>/), a campaign, group or episode key, a learned skill, a skill named
// on the command line, a satellite (config/knowledge/<name>.json). Names come from people, campaign
// files and the model itself (a reflection names its learned skill), so the rule is a whitelist:
// 1-128 characters of letters, digits, '.', '_' and '-', the first a letter or a digit. That rules
// out "", ".", "..", "/", "a/../../b", absolute paths, control characters and NUL, spaces, a leading
// '-' (an option) and a leading '.' (hidden). Callers refuse a bad name with the reason; nothing
// sanitises silently (two different names must never end up in one folder).
#pragma once

#include <string>
#include <string_view>

namespace sm::paths {

constexpr std::size_t kMaxNameLength = 128;

// "" when name is safe as one path component; else why not, starting with what ("episode id
// '../x' ..."), with control characters shown escaped.
std::string name_problem(std::string_view what, std::string_view name);
inline bool is_safe_name(std::string_view name) { return name_problem("", name).empty(); }

}  // namespace sm::paths
