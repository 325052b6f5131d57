#include "spacemind/skills/skill.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "spacemind/paths.hpp"

namespace sm::skills {

const char* to_string(SkillKind k) {
  switch (k) {
    case SkillKind::None: return "none";
    case SkillKind::Core: return "core";
    case SkillKind::Task: return "task";
    case SkillKind::Helper: return "helper";
  }
  return "?";
}

namespace {

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw SkillError(path + ":" + std::to_string(line) + ": " + what);
}

// Line of a node in the file: the front matter starts on line 2.
int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 2 : 1; }

std::string scalar(const YAML::Node& n, const std::string& key, const std::string& path) {
  if (!n.IsScalar()) fail(path, line_of(n), "'" + key + "' must be a string");
  return n.as<std::string>();
}

std::vector<std::string> string_list(const YAML::Node& n, const std::string& key, const std::string& path) {
  std::vector<std::string> out;
  if (n.IsScalar()) return {n.as<std::string>()};
  if (!n.IsSequence()) fail(path, line_of(n), "'" + key + "' must be a string or a list of strings");
  for (const auto& e : n) {
    if (!e.IsScalar()) fail(path, line_of(e), "'" + key + "' entries must be strings");
    out.push_back(e.as<std::string>());
  }
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

Skill parse_skill(const std::string& text, const std::string& path, const std::string& directory_name) {
  Skill s;
  s.path = path;
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || (line != "---" && line != "---\r"))
    fail(path, 1, "a SKILL.md must start with a '---' line opening its YAML front matter");
  std::string yaml;
  bool closed = false;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line == "---" || line == "---\r") {
      closed = true;
      break;
    }
    yaml += line + "\n";
  }
  if (!closed) fail(path, n, "the front matter is not closed by a '---' line");
  std::string rest((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  s.body = rest;
  YAML::Node fm;
  try {
    fm = YAML::Load(yaml);
  } catch (const YAML::Exception& e) { fail(path, e.mark.line >= 0 ? e.mark.line + 2 : 1, std::string("invalid YAML: ") + e.msg); }
  if (!fm.IsMap()) fail(path, 2, "the front matter must be a YAML mapping (key: value)");
  static const std::set<std::string> known = {
      "name",       "description",    "license",           "compatibility",   "allowed-tools",     "metadata",
      "source",     "status",         "decision_type",     "parent_skill",    "trigger_condition", "version",
      "task_scope", "run_mode_scope", "origin_episode_id", "base_snapshot_id"};
  for (const auto& kv : fm) {
    const std::string key = kv.first.as<std::string>();
    if (!known.count(key)) fail(path, line_of(kv.first), "unknown front-matter field '" + key + "'");
  }
  if (!fm["name"]) fail(path, 2, "missing required field 'name'");
  s.name = scalar(fm["name"], "name", path);
  if (!std::regex_match(s.name, std::regex("[a-z0-9]+(-[a-z0-9]+)*")) || s.name.size() > 64)
    fail(path, line_of(fm["name"]), "name '" + s.name + "' must be 1-64 lower-case letters, digits and single hyphens");
  if (!directory_name.empty() && s.name != directory_name)
    fail(path, line_of(fm["name"]), "name '" + s.name + "' must equal its directory name '" + directory_name + "'");
  if (!fm["description"]) fail(path, 2, "missing required field 'description'");
  s.description = scalar(fm["description"], "description", path);
  if (s.description.empty() || s.description.size() > 1024)
    fail(path, line_of(fm["description"]), "description must have 1-1024 characters (has " + std::to_string(s.description.size()) + ")");
  if (fm["license"]) s.license = scalar(fm["license"], "license", path);
  if (fm["compatibility"]) {
    s.compatibility = scalar(fm["compatibility"], "compatibility", path);
    if (s.compatibility.empty() || s.compatibility.size() > 500)
      fail(path, line_of(fm["compatibility"]), "compatibility must have 1-500 characters");
  }
  if (fm["allowed-tools"]) s.allowed_tools = scalar(fm["allowed-tools"], "allowed-tools", path);
  if (const auto md = fm["metadata"]) {
    if (!md.IsMap()) fail(path, line_of(md), "'metadata' must be a mapping");
    if (md["skill_kind"]) {
      const std::string k = scalar(md["skill_kind"], "metadata.skill_kind", path);
      if (k == "core")
        s.kind = SkillKind::Core;
      else if (k == "task")
        s.kind = SkillKind::Task;
      else if (k == "helper")
        s.kind = SkillKind::Helper;
      else
        fail(path, line_of(md["skill_kind"]), "metadata.skill_kind '" + k + "' must be core, task or helper (mode skills have none)");
    }
    if (md["routing_summary"]) s.routing_summary = scalar(md["routing_summary"], "metadata.routing_summary", path);
    if (md["routing_keywords"]) s.routing_keywords = string_list(md["routing_keywords"], "metadata.routing_keywords", path);
  }
  if (fm["source"]) {
    s.source = scalar(fm["source"], "source", path);
    if (s.source != "base" && s.source != "learned" && s.source != "overlay" && s.source != "rewrite")
      fail(path, line_of(fm["source"]), "source must be base, learned, overlay or rewrite");
  }
  if (fm["status"]) {
    s.status = scalar(fm["status"], "status", path);
    if (s.status != "active" && s.status != "disabled") fail(path, line_of(fm["status"]), "status must be active or disabled");
  }
  for (auto [key, field] : {std::pair{"decision_type", &s.decision_type}, std::pair{"parent_skill", &s.parent_skill},
                            std::pair{"trigger_condition", &s.trigger_condition}, std::pair{"origin_episode_id", &s.origin_episode_id},
                            std::pair{"base_snapshot_id", &s.base_snapshot_id}})
    if (fm[key]) *field = scalar(fm[key], key, path);
  if (fm["version"]) {
    try {
      s.version = fm["version"].as<int>();
    } catch (const YAML::Exception&) { fail(path, line_of(fm["version"]), "version must be an integer"); }
  }
  if (fm["task_scope"]) s.task_scope = string_list(fm["task_scope"], "task_scope", path);
  s.run_mode_scope = fm["run_mode_scope"] ? string_list(fm["run_mode_scope"], "run_mode_scope", path) : std::vector<std::string>{"*"};
  // Level-1 sections of the body.
  std::istringstream b(s.body);
  std::string title, current;
  bool in_section = false;
  while (std::getline(b, line)) {
    if (line.rfind("# ", 0) == 0) {
      if (in_section) s.sections.emplace_back(title, current);
      title = lower(line.substr(2));
      while (!title.empty() && (title.back() == '\r' || title.back() == ' ')) title.pop_back();
      current.clear();
      in_section = true;
    } else if (in_section) {
      current += line + "\n";
    }
  }
  if (in_section) s.sections.emplace_back(title, current);
  return s;
}

Skill load_skill(const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string file = (fs::path(dir) / "SKILL.md").string();
  std::ifstream in(file);
  if (!in) throw SkillError(file + ":1: missing SKILL.md in skill directory " + dir);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_skill(text, file, fs::path(dir).filename().string());
}

std::vector<Skill> load_catalogue(const std::vector<std::string>& roots) {
  namespace fs = std::filesystem;
  std::vector<Skill> out;
  std::set<std::string> seen;
  for (const auto& root : roots) {
    if (!fs::is_directory(root)) throw SkillError(root + ":1: skill root is not a directory");
    std::vector<fs::path> dirs;
    for (const auto& e : fs::directory_iterator(root))
      if (e.is_directory()) dirs.push_back(e.path());
    std::sort(dirs.begin(), dirs.end());
    for (const auto& d : dirs) {
      Skill s = load_skill(d.string());
      if (seen.insert(s.name).second) out.push_back(std::move(s));
    }
  }
  return out;
}

std::vector<Skill> load_catalogue(const std::string& roots) {
  if (roots.empty()) return load_catalogue(std::vector<std::string>{paths::skills_dir()});
  std::vector<std::string> list;
  for (std::size_t pos = 0; pos <= roots.size();) {
    std::size_t end = roots.find(':', pos);
    if (end == std::string::npos) end = roots.size();
    if (end > pos) list.push_back(roots.substr(pos, end - pos));
    pos = end + 1;
  }
  return load_catalogue(list);
}

}  // namespace sm::skills
