// SKILL.md files: YAML front matter (Agent Skills format plus SpaceMind's metadata and learned-skill
// fields) and a Markdown body split into level-1 sections. Errors name the file and line.
#pragma once

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace sm::skills {

enum class SkillKind { None, Core, Task, Helper };  // mode skills have no kind
const char* to_string(SkillKind kind);

struct Skill {
  std::string name;         // == directory name
  std::string description;  // <= 1024 characters
  std::string license, compatibility, allowed_tools;
  SkillKind kind = SkillKind::None;
  std::string routing_summary;
  std::vector<std::string> routing_keywords;
  // learned-skill fields
  std::string source = "base";    // base | learned | overlay | rewrite
  std::string status = "active";  // active | disabled
  std::string decision_type, parent_skill, trigger_condition, origin_episode_id, base_snapshot_id;
  int version = 0;
  std::vector<std::string> task_scope, run_mode_scope;        // run_mode_scope missing -> {"*"}
  std::string body;                                           // Markdown after the front matter
  std::vector<std::pair<std::string, std::string>> sections;  // level-1 heading (lower case) -> text
  std::string path;
};

// "<file>:<line>: <what>" — thrown for any malformed skill.
class SkillError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

Skill parse_skill(const std::string& text, const std::string& path, const std::string& directory_name);
Skill load_skill(const std::string& skill_dir);
// Every <root>/<name>/SKILL.md, roots in order, names sorted; the first occurrence of a name wins.
std::vector<Skill> load_catalogue(const std::vector<std::string>& roots);
// The same from a ':'-separated list of roots, as components take it in a param; empty: the
// shipped skills/ folder of the SpaceMind home.
std::vector<Skill> load_catalogue(const std::string& roots);

}  // namespace sm::skills
