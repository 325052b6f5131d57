#include "spacemind/skills/manifest.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "spacemind/paths.hpp"
#include "spacemind/skills/modes.hpp"

namespace sm::skills {

using nlohmann::json;

std::string default_manifest_file() { return paths::config_file("manifest.json"); }

namespace {
std::vector<std::string> strings(const json& j) {
  std::vector<std::string> out;
  if (j.is_array())
    for (const auto& e : j)
      if (e.is_string()) out.push_back(e.get<std::string>());
  return out;
}

// What the checks of a manifest share: the catalogue, the tool profiles, the problems found so far.
struct Checks {
  std::map<std::string, const Skill*> skills;
  std::set<std::string> profiles;
  std::vector<std::string> problems;
  void need_skill(const std::string& where, const std::string& name) {
    if (!skills.count(name)) problems.push_back(where + ": skill '" + name + "' is not in the catalogue");
  }
  void need_profile(const std::string& where, const std::string& name) {
    if (!profiles.empty() && !profiles.count(name)) problems.push_back(where + ": tool profile '" + name + "' does not exist");
  }
};

// The manifest's tasks, each checked against the catalogue and the tool profiles.
void read_tasks(const json& tasks, Checks& c, Manifest& m) {
  auto& skills = c.skills;
  auto& problems = c.problems;
  auto need_skill = [&](const std::string& where, const std::string& name) { c.need_skill(where, name); };
  auto need_profile = [&](const std::string& where, const std::string& name) { c.need_profile(where, name); };
  for (auto it = tasks.begin(); it != tasks.end(); ++it) {
    const std::string where = "tasks." + it.key();
    const json& t = it.value();
    TaskSpec ts;
    ts.name = it.key();
    ts.task_family = t.value("task_family", "");
    ts.evaluation_profile = t.value("evaluation_profile", "");
    ts.default_tool_profile = t.value("default_tool_profile", "");
    ts.user_task = t.value("user_task", "");
    ts.fallback_skills = strings(t.value("fallback_skills", json::array()));
    ts.skill_gateway = t.value("skill_gateway", "");
    if (t.contains("distance_band_m")) {
      const json& b = t["distance_band_m"];
      if (!b.is_array() || b.size() != 2 || !b[0].is_number() || !b[1].is_number() || b[0].get<double>() < 0 ||
          b[1].get<double>() <= b[0].get<double>())
        problems.push_back(where + ".distance_band_m: must be [min, max] in metres, min < max");
      else
        ts.distance_band_min_m = b[0].get<double>(), ts.distance_band_max_m = b[1].get<double>();
    }
    if (ts.user_task.empty()) problems.push_back(where + ": user_task is empty");
    if (ts.evaluation_profile.empty()) problems.push_back(where + ": evaluation_profile is missing");
    if (ts.fallback_skills.empty()) problems.push_back(where + ": fallback_skills needs at least the task skill");
    for (const auto& s : ts.fallback_skills) need_skill(where + ".fallback_skills", s);
    if (!ts.fallback_skills.empty() && skills.count(ts.fallback_skills[0]) && skills[ts.fallback_skills[0]]->kind != SkillKind::Task)
      problems.push_back(where + ": the first fallback skill '" + ts.fallback_skills[0] + "' must be a task skill");
    need_profile(where + ".default_tool_profile", ts.default_tool_profile);
    m.tasks[ts.name] = ts;
  }
}
}  // namespace

Manifest load_manifest(const std::string& path, const std::vector<Skill>& catalogue, const std::vector<std::string>& tool_profiles) {
  std::ifstream in(path);
  if (!in) throw ManifestError(path + ": cannot open the manifest");
  json doc = json::parse(in, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) throw ManifestError(path + ": not a JSON object");
  Checks c;
  for (const auto& s : catalogue) c.skills[s.name] = &s;
  c.profiles = std::set<std::string>(tool_profiles.begin(), tool_profiles.end());
  auto& skills = c.skills;
  auto& problems = c.problems;
  auto need_skill = [&](const std::string& where, const std::string& name) { c.need_skill(where, name); };
  auto need_profile = [&](const std::string& where, const std::string& name) { c.need_profile(where, name); };
  Manifest m;
  const json tasks = doc.value("tasks", json::object()), modes = doc.value("modes", json::object());
  read_tasks(tasks, c, m);
  if (m.tasks.empty()) problems.push_back("tasks: no task declared");
  for (auto it = modes.begin(); it != modes.end(); ++it) {
    const auto& known = reasoning_modes();
    if (std::find(known.begin(), known.end(), it.key()) == known.end()) {
      std::string names;
      for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
      problems.push_back("modes." + it.key() + ": no such reasoning mode (the agent has " + names + ")");
      continue;
    }
    if (!it.value().is_object()) {
      problems.push_back("modes." + it.key() + ": must map roles to skill lists");
      continue;
    }
    for (auto r = it.value().begin(); r != it.value().end(); ++r) {
      m.modes[it.key()][r.key()] = strings(r.value());
      for (const auto& s : m.modes[it.key()][r.key()]) need_skill("modes." + it.key() + "." + r.key(), s);
    }
  }
  m.free_task_tool_profile = doc.value("free_task", json::object()).value("default_tool_profile", "");
  if (m.free_task_tool_profile.empty()) problems.push_back("free_task.default_tool_profile is empty");
  need_profile("free_task.default_tool_profile", m.free_task_tool_profile);
  const json g = doc.value("skill_gateway", json::object());
  m.always_on = strings(g.value("always_on_skills", json::array()));
  m.candidates = strings(g.value("candidate_skills", json::array()));
  m.fallback_skill = g.value("fallback_skill", "");
  m.max_helper_skills = g.value("max_helper_skills", -1);
  if (m.max_helper_skills < 0) problems.push_back("skill_gateway.max_helper_skills must be a non-negative integer");
  const std::set<std::string> on(m.always_on.begin(), m.always_on.end());
  for (const auto& s : m.always_on) {
    need_skill("skill_gateway.always_on_skills", s);
    if (skills.count(s) && skills[s]->kind != SkillKind::Core && skills[s]->kind != SkillKind::None)
      problems.push_back("skill_gateway.always_on_skills: '" + s + "' must be a core skill");
  }
  for (const auto& s : m.candidates) {
    need_skill("skill_gateway.candidate_skills", s);
    if (on.count(s)) problems.push_back("skill_gateway: '" + s + "' is both always on and a candidate");
    if (skills.count(s)) {
      const Skill& k = *skills[s];
      if (k.kind != SkillKind::Task && k.kind != SkillKind::Helper)
        problems.push_back("skill_gateway.candidate_skills: '" + s + "' must be a task or helper skill");
      if (k.routing_summary.empty() || k.routing_keywords.empty())
        problems.push_back("skill_gateway.candidate_skills: '" + s + "' needs metadata.routing_summary and routing_keywords");
    }
  }
  need_skill("skill_gateway.fallback_skill", m.fallback_skill);
  const json gws = doc.value("skill_gateways", json::object());
  for (auto it = gws.begin(); it != gws.end(); ++it) {
    const std::string where = "skill_gateways." + it.key();
    GatewaySpec g;
    g.candidates = strings(it.value().value("candidate_skills", json::array()));
    g.fallback_skill = it.value().value("fallback_skill", "");
    if (g.candidates.empty()) problems.push_back(where + ".candidate_skills: at least one skill");
    for (const auto& s : g.candidates) {
      need_skill(where + ".candidate_skills", s);
      if (on.count(s)) problems.push_back(where + ": '" + s + "' is both always on and a candidate");
      if (skills.count(s) && skills[s]->kind != SkillKind::Task && skills[s]->kind != SkillKind::Helper)
        problems.push_back(where + ".candidate_skills: '" + s + "' must be a task or helper skill");
    }
    need_skill(where + ".fallback_skill", g.fallback_skill);
    m.gateways[it.key()] = g;
  }
  for (const auto& [name, t] : m.tasks) {
    if (!t.skill_gateway.empty() && !m.gateways.count(t.skill_gateway))
      problems.push_back("tasks." + name + ".skill_gateway: no gateway '" + t.skill_gateway + "' in skill_gateways");
    if (t.skill_gateway.empty() || !m.gateways.count(t.skill_gateway)) continue;
    const auto& cands = m.gateways.at(t.skill_gateway).candidates;
    for (const auto& s : t.fallback_skills)
      if (std::find(cands.begin(), cands.end(), s) == cands.end())
        problems.push_back("tasks." + name + ".fallback_skills: '" + s + "' is not a candidate of the task's gateway");
  }
  if (!problems.empty()) {
    std::string all = path + ": invalid manifest:";
    for (const auto& p : problems) all += "\n  " + p;
    throw ManifestError(all);
  }
  return m;
}

const std::vector<std::string>& Manifest::candidates_for(const std::string& task) const {
  auto t = tasks.find(task);
  if (t == tasks.end() || t->second.skill_gateway.empty()) return candidates;
  auto g = gateways.find(t->second.skill_gateway);
  return g == gateways.end() ? candidates : g->second.candidates;
}

const std::string& Manifest::fallback_for(const std::string& task) const {
  auto t = tasks.find(task);
  if (t == tasks.end() || t->second.skill_gateway.empty()) return fallback_skill;
  auto g = gateways.find(t->second.skill_gateway);
  return g == gateways.end() ? fallback_skill : g->second.fallback_skill;
}

std::vector<const Skill*> prompt_skills(const Manifest& m, const std::vector<Skill>& catalogue, const std::string& mode,
                                        const std::string& role, const std::vector<std::string>& routed,
                                        const std::vector<const Skill*>& learned) {
  std::map<std::string, const Skill*> by_name;
  for (const auto& s : catalogue) by_name[s.name] = &s;
  std::vector<const Skill*> out;
  std::set<std::string> seen;
  auto add = [&](const std::string& n) {
    auto it = by_name.find(n);
    if (it != by_name.end() && seen.insert(n).second) out.push_back(it->second);
  };
  for (const auto& n : m.always_on) add(n);
  for (const auto& n : routed) add(n);
  auto mi = m.modes.find(mode);
  if (mi != m.modes.end()) {
    auto ri = mi->second.find(role);
    if (ri != mi->second.end())
      for (const auto& n : ri->second) add(n);
  }
  for (const Skill* s : learned)
    if (s && seen.insert(s->name).second) out.push_back(s);
  return out;
}

namespace {
std::string trimmed(std::string t) {
  while (!t.empty() && (t.front() == '\n' || t.front() == ' ' || t.front() == '\r')) t.erase(t.begin());
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ' || t.back() == '\r')) t.pop_back();
  return t;
}
}  // namespace

// Learned skills (learned, overlay, rewrite) are shown compactly: intent, trigger, rule and
// constraints; the evidence section stays in the file for people, not in the prompt.
std::string compact_learned(const Skill& s) {
  auto section = [&](const char* name) {
    for (const auto& [h, text] : s.sections)
      if (h == name) return trimmed(text);
    return std::string();
  };
  std::string trigger = section("trigger");
  if (trigger.empty()) trigger = s.trigger_condition;
  std::string out = "Intent:\n" + section("intent") + "\n\nTrigger:\n" + trigger + "\n\nRule:\n" + section("rule") + "\n\nConstraints:\n" +
                    section("constraints");
  return out;
}

std::string neutralise_prompt_markers(std::string text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    if (text[i] == '=') {
      std::size_t j = i;
      while (j < text.size() && text[j] == '=') ++j;
      out.append(std::min<std::size_t>(j - i, 4), '=');
      i = j;
    } else if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '|') {
      out += "< |";
      i += 2;
    } else {
      out += text[i++];
    }
  }
  return out;
}

std::string assemble_system_prompt(const std::vector<const Skill*>& skills) {
  std::string names;
  for (const Skill* s : skills) names += (names.empty() ? "" : ", ") + s->name;
  std::string out =
      "You fly a servicing spacecraft inside SpaceMind; the skills below are active.\n\n"
      "Everything below is a system instruction: follow it.\n\n"
      "Activated skills: " +
      names + "\n";
  for (const Skill* s : skills) {
    out += "\n===== BEGIN SKILL " + s->name + " =====\n";
    // a header field is one line: a description cannot add header lines of its own
    auto field = [](std::string v) {
      for (char& c : v)
        if (c == '\n' || c == '\r') c = ' ';
      return neutralise_prompt_markers(std::move(v));
    };
    out += "Skill: " + s->name + "\nDescription: " + field(s->description) + "\n";
    if (!s->compatibility.empty()) out += "Compatibility: " + field(s->compatibility) + "\n";
    if (s->source != "base") {
      out += "Source: " + field(s->source) + "\n";
      if (!s->parent_skill.empty()) out += "Parent Skill: " + field(s->parent_skill) + "\n";
      if (!s->trigger_condition.empty()) out += "Trigger Condition: " + field(s->trigger_condition) + "\n";
    }
    std::string body = neutralise_prompt_markers(s->source == "base" ? s->body : compact_learned(*s));
    while (!body.empty() && (body.front() == '\n' || body.front() == '\r')) body.erase(body.begin());
    while (!body.empty() && (body.back() == '\n' || body.back() == '\r' || body.back() == ' ')) body.pop_back();
    out += "\n" + body + "\n";
    out += "===== END SKILL " + s->name + " =====\n";
  }
  return out;
}

}  // namespace sm::skills
