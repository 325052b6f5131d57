// The stand-in's answers to the calls that are not a step's decision (plan, select, route, reflect,
// score), and the reply to a request (pilot.hpp: answer).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "pilot.hpp"
#include "pilot_parts.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::standin {

namespace {

json tool_message(const Action& a, const std::string& content) {
  return {
      {"role", "assistant"},
      {"content", content},
      {"tool_calls",
       json::array({{{"id", "call_standin_1"}, {"type", "function"}, {"function", {{"name", a.tool}, {"arguments", a.args.dump()}}}}})}};
}
json text_message(const std::string& content) { return {{"role", "assistant"}, {"content", content}}; }

std::string risk_of(const Action& a) {
  if (a.tool != "set_position") return "low";
  double d = std::fabs(a.args.value("dx", 0.0)) + std::fabs(a.args.value("dy", 0.0)) + std::fabs(a.args.value("dz", 0.0));
  return d > 2.0 ? "medium" : "low";
}

json plan(const Prompt& p, const PilotOptions& o) {
  Action a = decide(p, o);
  json cands = json::array();
  cands.push_back({{"action", a.tool}, {"args", a.args}, {"predicted_outcome", a.reason}, {"risk", risk_of(a)}, {"score", 0.8}});
  Action half = a;
  if (a.tool == "set_position" || a.tool == "set_attitude")
    for (auto it = half.args.begin(); it != half.args.end(); ++it) *it = r2(it->get<double>() / 2);
  cands.push_back({{"action", half.tool},
                   {"args", half.args},
                   {"predicted_outcome", "Half of the first candidate: slower but more cautious."},
                   {"risk", "low"},
                   {"score", 0.55}});
  cands.push_back({{"action", "set_position"},
                   {"args", {{"dx", 0.0}, {"dy", 0.0}, {"dz", 0.0}}},
                   {"predicted_outcome", "Hold and observe again; no progress."},
                   {"risk", "low"},
                   {"score", 0.2}});
  return {{"candidates", cands}, {"selected", 0}, {"reasoning", a.reason}};
}

json select(const Prompt& p, const PilotOptions& o) {
  std::optional<json> j;
  for (const auto& cand : vlm::json_candidates(p.text)) {
    auto x = vlm::parse_lenient(cand);
    if (x && x->is_object() && x->contains("candidates")) {
      j = x;
      break;
    }
  }
  if (j && j->contains("candidates") && (*j)["candidates"].is_array() && !(*j)["candidates"].empty()) {
    const json& c = (*j)["candidates"];
    int best = -1;
    double best_score = -1e9;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!c[i].is_object()) continue;
      double s = c[i].contains("score") && c[i]["score"].is_number() ? c[i]["score"].get<double>() : 0;
      if (c[i].value("risk", "low") == "high") s -= 1.0;
      if (s > best_score) best_score = s, best = static_cast<int>(i);
    }
    if (best >= 0)
      return {{"selected", best},
              {"action", c[best].value("action", "")},
              {"args", c[best].value("args", json::object())},
              {"reasoning", "Candidate " + std::to_string(best) + " has the best score for its risk."}};
  }
  Action a = decide(p, o);
  return {{"action", a.tool}, {"args", a.args}, {"reasoning", a.reason}};
}

json route(const Prompt& p) {
  auto j = vlm::extract_json_object(p.text);
  if (!j || !j->contains("skill_catalog"))
    return {{"primary_skill", ""}, {"helper_skills", json::array()}, {"reason", "no routing request found"}};
  const std::string task = lower(j->value("user_task", "") + " " + j->value("task_family", "") + " " + j->value("task_name", ""));
  std::set<std::string> tools;
  for (const auto& t : j->value("allowed_tools", json::array())) tools.insert(t.get<std::string>());
  const int max_helpers = j->value("max_helper_skills", 2);
  std::string best;
  int best_score = -1;
  std::vector<std::pair<int, std::string>> helpers;
  for (const auto& s : (*j)["skill_catalog"]) {
    int score = 0;
    for (const auto& k : s.value("routing_keywords", json::array()))
      if (k.is_string() && has(task, lower(k.get<std::string>()))) ++score;
    bool fits = true;
    for (const auto& t : s.value("allowed_tools_hint", json::array()))
      if (!tools.count(t.get<std::string>())) fits = false;
    const std::string name = s.value("name", ""), kind = s.value("skill_kind", "");
    if (kind == "task" && fits && score > best_score) best_score = score, best = name;
    if (kind == "helper" && fits) {
      // helpers the task text calls for even without a keyword
      if (name == "distance-strategy" && std::regex_search(task, std::regex(R"([0-9] m\b)"))) score += 2;
      if (name == "target-recovery" && (has(task, "not in view") || has(task, "find it"))) score += 2;
      if (name == "perception-strategy" && has(task, "inspect")) score += 2;
      if (score > 0) helpers.push_back({-score, name});
    }
  }
  std::sort(helpers.begin(), helpers.end());
  json h = json::array();
  for (const auto& e : helpers)
    if (static_cast<int>(h.size()) < max_helpers) h.push_back(e.second);
  return {{"primary_skill", best},
          {"helper_skills", h},
          {"reason", "The task text matches " + best + "'s keywords; helpers chosen for what the task needs."}};
}

json reflect(const Prompt& p) {
  auto pos = p.text.find("Episode summary");
  auto j = vlm::extract_json_object(pos == std::string::npos ? p.text : p.text.substr(pos));
  if (!j || !j->contains("success")) return {{"decision_type", "no_change"}, {"reason", "no episode summary found"}};
  if ((*j)["success"].is_boolean() && (*j)["success"].get<bool>())
    return {{"decision_type", "no_change"},
            {"target_skill", ""},
            {"parent_skill", ""},
            {"description", ""},
            {"trigger_condition", ""},
            {"reason", "The episode succeeded; it shows no new robust rule."},
            {"intent", ""},
            {"rule", ""},
            {"constraints", ""},
            {"evidence", ""},
            {"status", "active"}};
  const std::string fm = j->value("failure_mode", "failure");
  const std::string task = j->value("task", "task"), mode = j->value("run_mode", j->value("mode", "standard"));
  std::string rule = "Approach in smaller steps and sense again before each translation.";
  std::string trigger = "The situation that led to " + fm + " recurs.";
  if (fm == "timeout" || fm == "out_of_band")
    rule = "When the range is known and the target is centred, translate by 80% of the remaining distance instead of small steps.";
  // an approach judged by apparent size (no range in the episode) that stopped short: the lesson
  // its own policy can use, in the words it reads (see decide())
  const std::string profile = j->value("tool_profile", "");
  if (fm == "out_of_band" && profile == "vision_only") {
    trigger = "No LiDAR range is given and the target looks large in the image.";
    rule = "Keep approaching in short steps until the target fills at least 85% of the image width before holding.";
  }
  if (fm == "target_lost") rule = "Centre the target before every translation; if it leaves the view, turn back the way it went.";
  if (fm == "collision" || fm == "overshoot") rule = "Inside 4 m, translate at most half of the remaining distance and re-measure.";
  return {{"decision_type", "create"},
          {"target_skill", task + "-" + mode + "-lesson"},
          {"parent_skill", ""},
          {"description", "Lesson from a " + fm + " episode of " + task + "."},
          {"trigger_condition", trigger},
          {"reason", "The episode ended with " + fm + "."},
          {"intent", "Avoid " + fm + "."},
          {"rule", rule},
          {"constraints", "Never exceed the safety limits; keep the target in view."},
          {"evidence", "episode " + j->value("episode_id", "")},
          {"status", "active"}};
}

json score(const Prompt& p) {
  std::string t = lower(p.text);
  auto pos = t.find("diagnosis");
  const std::string diag = pos == std::string::npos ? t : t.substr(pos);
  auto labels = vlm::extract_json_object(p.text);
  auto words_hit = [&](const std::string& ref) {
    std::regex w("[a-z0-9]{4,}");
    std::string r = lower(ref);
    int n = 0, hit = 0;
    for (auto it = std::sregex_iterator(r.begin(), r.end(), w); it != std::sregex_iterator(); ++it, ++n)
      if (has(diag, (*it).str())) ++hit;
    return n ? static_cast<double>(hit) / n : 0.0;
  };
  json b = {{"type", 0.0}, {"components", 0.0}, {"appearance", 0.0}, {"function", 0.0}, {"status", 0.0}};
  if (labels) {
    auto str = [&](const char* k) {
      return labels->contains(k) && (*labels)[k].is_string() ? (*labels)[k].get<std::string>() : std::string();
    };
    b["type"] = r2(20 * std::min(1.0, 1.5 * words_hit(str("type"))));
    double comp = 0;
    if (labels->contains("key_components") && (*labels)["key_components"].is_array())
      for (const auto& c : (*labels)["key_components"])
        if (c.is_string() && words_hit(c.get<std::string>()) >= 0.5) comp += 5;
    b["components"] = std::min(30.0, comp);
    b["appearance"] = r2(20 * std::min(1.0, 1.5 * words_hit(str("visual_appearance"))));
    b["function"] = r2(15 * std::min(1.0, 1.5 * words_hit(str("function"))));
    b["status"] = r2(15 * std::min(1.0, 1.5 * words_hit(str("status"))));
  }
  double total = 0;
  for (auto it = b.begin(); it != b.end(); ++it) total += it->get<double>();
  return {
      {"score", r2(total)}, {"breakdown", b}, {"reason", "Word overlap of the diagnosis with each labelled dimension (stand-in scorer)."}};
}

}  // namespace

json answer(const json& body, const PilotOptions& o, CallType* type_out) {
  Prompt p = parse_request(body);
  CallType t = classify(p);
  if (type_out) *type_out = t;
  switch (t) {
    case CallType::Decision: {
      Action a = decide(p, o);
      return tool_message(a, a.reason);
    }
    case CallType::React: {
      Action a = decide(p, o);
      return tool_message(a, "Thought: " + a.reason);
    }
    case CallType::Plan: return text_message(plan(p, o).dump());
    case CallType::Select: return text_message(select(p, o).dump());
    case CallType::Route: return text_message(route(p).dump());
    case CallType::Reflect: return text_message(reflect(p).dump());
    case CallType::Report: {
      // the report the pilot wrote when it terminated (quoted back in this call), else a new one
      View v = p.images.empty() ? View{} : look(p.images[0], o.hfov_deg);
      std::string r = inspection_report(p, v);
      const auto said = p.text.find("You ended the inspection with: Type: ");
      if (said != std::string::npos) {
        const auto start = said + std::string("You ended the inspection with: ").size();
        const auto end = p.text.find("\n", start);
        r = p.text.substr(start, end == std::string::npos ? std::string::npos : end - start);
      }
      auto field = [&](const char* name, const char* next) {
        auto a = r.find(std::string(name) + ": ");
        auto b = next ? r.find(std::string(". ") + next + ": ") : std::string::npos;
        if (a == std::string::npos) return std::string();
        a += std::string(name).size() + 2;
        return r.substr(a, (b == std::string::npos ? r.size() - 1 : b) - a);
      };
      return text_message(json({{"type", field("Type", "Components")},
                                {"components", field("Components", "Appearance")},
                                {"appearance", field("Appearance", "Function")},
                                {"function", field("Function", "Status")},
                                {"status", field("Status", nullptr)}})
                              .dump());
    }
    case CallType::Score: return text_message(score(p).dump());
    case CallType::Summary: {
      // keep the recorded lines that carry numbers, at most five
      std::string out;
      int n = 0;
      std::istringstream in(p.text);
      for (std::string line; std::getline(in, line) && n < 5;)
        if (line.rfind("- ", 0) == 0) out += line + "\n", ++n;
      return text_message(out.empty() ? "No older steps worth keeping." : out);
    }
    case CallType::Text: break;
  }
  return text_message("SpaceMind stand-in pilot (not a VLM): no rule for this request; it holds no tool call.");
}

}  // namespace sm::standin
