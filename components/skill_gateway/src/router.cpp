#include "spacemind/skill_gateway/router.hpp"

#include <algorithm>
#include <set>
#include <sstream>

#include "spacemind/vlm/json_text.hpp"

namespace sm::skills {

using nlohmann::json;

std::vector<std::string> RouteDecision::selected() const {
  std::vector<std::string> out{primary};
  out.insert(out.end(), helpers.begin(), helpers.end());
  return out;
}

std::vector<std::string> allowed_tools_of(const Skill& skill) {
  std::string s = skill.allowed_tools;
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

const Skill* Router::candidate(const RouteInput& in, const std::string& name) const {
  const auto& cands = manifest_.candidates_for(in.task_name);
  if (std::find(cands.begin(), cands.end(), name) == cands.end()) return nullptr;
  for (const auto& s : catalogue_)
    if (s.name == name) return &s;
  return nullptr;
}

std::vector<std::string> Router::mode_skills(const std::string& mode) const {
  std::vector<std::string> out;
  auto it = manifest_.modes.find(mode);
  if (it == manifest_.modes.end()) return out;
  for (const auto& role : it->second)
    for (const auto& s : role.second)
      if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  return out;
}

std::string Router::system_prompt() const {
  return "You are the skill gateway of SpaceMind, a system in which a vision-language model flies a servicing "
         "spacecraft. Before an episode starts you choose which skills the pilot model will be given.\n"
         "Rules:\n"
         "- Choose only skills from skill_catalog, spelled exactly as listed. Never invent a name.\n"
         "- primary_skill: exactly one skill whose skill_kind is \"task\", the one that matches user_task.\n"
         "- helper_skills: zero or more skills whose skill_kind is \"helper\", at most max_helper_skills, none equal "
         "to primary_skill. Choose a helper only when the task needs it.\n"
         "- A skill whose allowed_tools_hint names tools that are not in allowed_tools cannot be used.\n"
         "- Answer with one JSON object and nothing else (no code fence, no prose): "
         "{\"primary_skill\": \"...\", \"helper_skills\": [\"...\"], \"reason\": \"one sentence\"}";
}

json Router::user_message(const RouteInput& in) const {
  json catalog = json::array();
  for (const auto& name : manifest_.candidates_for(in.task_name)) {
    const Skill* s = candidate(in, name);
    if (!s) continue;
    catalog.push_back({{"name", s->name},
                       {"skill_kind", to_string(s->kind)},
                       {"routing_summary", s->routing_summary},
                       {"routing_keywords", s->routing_keywords},
                       {"description", s->description},
                       {"allowed_tools_hint", allowed_tools_of(*s)}});
  }
  std::string family;
  auto t = manifest_.tasks.find(in.task_name);
  if (t != manifest_.tasks.end()) family = t->second.task_family;
  std::vector<std::string> tools = in.visible_tools;
  std::sort(tools.begin(), tools.end());
  return {{"task_name", in.task_name.empty() ? "free-task" : in.task_name},
          {"task_kind", t != manifest_.tasks.end() ? "predefined" : "freeform"},
          {"task_family", family.empty() ? "freeform" : family},
          {"run_mode", in.mode},
          {"tool_profile", in.tool_profile},
          {"allowed_tools", tools},
          {"max_helper_skills", manifest_.max_helper_skills},
          {"user_task", in.user_task},
          {"skill_catalog", catalog}};
}

json Router::reply_schema() const {
  return {{"type", "object"},
          {"properties",
           {{"primary_skill", {{"type", "string"}}},
            {"helper_skills", {{"type", "array"}, {"items", {{"type", "string"}}}, {"maxItems", manifest_.max_helper_skills}}},
            {"reason", {{"type", "string"}}}}},
          {"required", {"primary_skill", "helper_skills", "reason"}},
          {"additionalProperties", false}};
}

std::string Router::check_selection(const RouteInput& in, const std::string& primary, const std::vector<std::string>& helpers) const {
  const Skill* p = candidate(in, primary);
  if (!p) return "primary_skill '" + primary + "' is not in the catalogue";
  if (p->kind != SkillKind::Task) return "primary_skill '" + primary + "' is not a task skill";
  if (static_cast<int>(helpers.size()) > manifest_.max_helper_skills)
    return std::to_string(helpers.size()) + " helper skills, at most " + std::to_string(manifest_.max_helper_skills) + " allowed";
  std::set<std::string> visible(in.visible_tools.begin(), in.visible_tools.end());
  auto fits = [&](const Skill& s) -> std::string {
    for (const auto& t : allowed_tools_of(s))
      if (!visible.count(t)) return "skill '" + s.name + "' needs tool '" + t + "', which profile '" + in.tool_profile + "' does not show";
    return "";
  };
  if (auto why = fits(*p); !why.empty()) return why;
  for (const auto& h : helpers) {
    if (h == primary) return "helper '" + h + "' repeats the primary skill";
    const Skill* s = candidate(in, h);
    if (!s) return "helper '" + h + "' is not in the catalogue";
    if (s->kind == SkillKind::Task) return "helper '" + h + "' is a task skill (a second task skill)";
    if (s->kind != SkillKind::Helper) return "helper '" + h + "' is not a helper skill";
    if (auto why = fits(*s); !why.empty()) return why;
  }
  return "";
}

RouteDecision Router::fallback(const RouteInput& in, const std::string& reason) const {
  RouteDecision d;
  d.fallback_used = true;
  d.reason = reason;
  d.mode_skills = mode_skills(in.mode);
  for (const auto& n : manifest_.candidates_for(in.task_name))
    if (candidate(in, n)) ++d.candidate_count;
  auto t = manifest_.tasks.find(in.task_name);
  std::vector<std::string> skills;
  if (t != manifest_.tasks.end())
    skills = t->second.fallback_skills;
  else
    skills = {manifest_.fallback_for(in.task_name)};
  // the declared fallback must also fit the visible tools: drop helpers that do not
  std::set<std::string> visible(in.visible_tools.begin(), in.visible_tools.end());
  d.primary = skills.empty() ? manifest_.fallback_for(in.task_name) : skills[0];
  for (std::size_t i = 1; i < skills.size(); ++i) {
    bool ok = true;
    for (const auto& s : catalogue_)
      if (s.name == skills[i])
        for (const auto& tool : allowed_tools_of(s)) ok = ok && visible.count(tool);
    if (ok) d.helpers.push_back(skills[i]);
  }
  return d;
}

RouteDecision Router::decide(const RouteInput& in, const std::optional<std::string>& reply, const std::string& failure) const {
  if (!reply) {
    RouteDecision d = fallback(in, "router_invalid_json: " + (failure.empty() ? std::string("no reply") : failure));
    return d;
  }
  auto finish = [&](RouteDecision d) {
    d.raw_response = reply->substr(0, 4000);
    return d;
  };
  auto j = vlm::extract_json_object(*reply);
  if (!j) return finish(fallback(in, "router_invalid_json: the reply holds no JSON object"));
  if (!j->contains("primary_skill") || !(*j)["primary_skill"].is_string())
    return finish(fallback(in, "router_invalid_selection: primary_skill missing or not a string"));
  std::vector<std::string> helpers;
  if (j->contains("helper_skills")) {
    const json& h = (*j)["helper_skills"];
    if (!h.is_array()) return finish(fallback(in, "router_invalid_selection: helper_skills is not a list"));
    for (const auto& e : h) {
      if (!e.is_string()) return finish(fallback(in, "router_invalid_selection: helper_skills holds a non-string"));
      helpers.push_back(e.get<std::string>());
    }
  }
  const std::string primary = (*j)["primary_skill"].get<std::string>();
  if (auto why = check_selection(in, primary, helpers); !why.empty()) return finish(fallback(in, "router_invalid_selection: " + why));
  RouteDecision d;
  d.primary = primary;
  for (const auto& h : helpers)
    if (std::find(d.helpers.begin(), d.helpers.end(), h) == d.helpers.end()) d.helpers.push_back(h);
  d.reason = j->contains("reason") && (*j)["reason"].is_string() ? (*j)["reason"].get<std::string>() : "";
  if (d.reason.find_first_not_of(" \t\n") == std::string::npos) d.reason = "router_selected_skills";
  d.mode_skills = mode_skills(in.mode);
  for (const auto& n : manifest_.candidates_for(in.task_name))
    if (candidate(in, n)) ++d.candidate_count;
  return finish(d);
}

}  // namespace sm::skills
