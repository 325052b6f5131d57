// The quality gate and its text measures: see gate.hpp.
#include "spacemind/evolution/gate.hpp"

#include "text.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

namespace sm::evolution {

using nlohmann::json;

namespace {

// Raw lower-case words, in order ("keep-out" -> "keep", "out"; "set_position" stays one word).
std::vector<std::string> words(const std::string& text) {
  std::vector<std::string> out;
  std::string w;
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '_')
      w += static_cast<char>(std::tolower(c));
    else if (!w.empty())
      out.push_back(w), w.clear();
  }
  if (!w.empty()) out.push_back(w);
  return out;
}

// Light stemming: enough that moving/moved/moves and checks/checking meet.
std::string stem(std::string w) {
  if (w.find('_') != std::string::npos || w.size() <= 4) return w;
  for (const char* suf :
       {"ations", "ation", "ingly", "ings", "ing", "edly", "ness", "ments", "ment", "ies", "ied", "ed", "es", "ly", "s"}) {
    const std::string s(suf);
    if (w.size() > s.size() + 2 && w.compare(w.size() - s.size(), s.size(), s) == 0) {
      w.erase(w.size() - s.size());
      if (s == "ies" || s == "ied") w += "y";
      break;
    }
  }
  if (w.size() > 3 && w.back() == 'e') w.pop_back();  // move/mov, measure/measur
  return w;
}

const std::map<std::string, std::string>& synonyms() {
  static const std::map<std::string, std::string> m = {
      {"increase", "raise"}, {"boost", "raise"},       {"higher", "raise"},      {"brighten", "raise"},
      {"up", "raise"},       {"decrease", "lower"},    {"reduce", "lower"},      {"cut", "lower"},
      {"smaller", "lower"},  {"halve", "lower"},       {"shorten", "lower"},     {"if", "when"},
      {"whenever", "when"},  {"once", "when"},         {"while", "when"},        {"dim", "dark"},
      {"dimmer", "dark"},    {"darker", "dark"},       {"underexposed", "dark"}, {"black", "dark"},
      {"motion", "move"},    {"translation", "move"},  {"translate", "move"},    {"step", "move"},
      {"approach", "move"},  {"spacecraft", "target"}, {"satellite", "target"},  {"object", "target"},
      {"distance", "range"}, {"close", "near"},        {"closer", "near"},       {"one", "1"},
      {"two", "2"},          {"three", "3"},           {"half", "0_5"},          {"picture", "image"},
      {"frame", "image"},    {"photo", "image"},       {"view", "image"},        {"first", "before"},
      {"prior", "before"},
  };
  return m;
}

const std::set<std::string>& stop_words() {
  static const std::set<std::string> s = {
      "a",     "an",      "the",    "and",  "or",     "of",     "to",   "in",   "on",   "at",   "by",    "for",   "with", "is",    "are",
      "be",    "it",      "its",    "this", "that",   "then",   "than", "so",   "as",   "any",  "each",  "every", "too",  "looks", "look",
      "seems", "appears", "should", "must", "always", "please", "you",  "your", "from", "into", "there", "will",  "can",  "do",    "does"};
  return s;
}

std::string canon(const std::string& w) {
  auto it = synonyms().find(w);
  return stem(it == synonyms().end() ? w : it->second);
}

}  // namespace

std::vector<std::string> content_words(const std::string& text) {
  std::vector<std::string> out;
  for (const auto& w : words(text))
    if (!stop_words().count(w)) out.push_back(canon(w));
  return out;
}

double similarity(const std::string& a, const std::string& b) {
  const auto wa = content_words(a), wb = content_words(b);
  const std::set<std::string> A(wa.begin(), wa.end()), B(wb.begin(), wb.end());
  if (A.empty() && B.empty()) return 1.0;
  std::size_t inter = 0;
  for (const auto& w : A) inter += B.count(w);
  return static_cast<double>(inter) / static_cast<double>(A.size() + B.size() - inter);
}

// ------------------------------------------------------------------------------------------ safety
std::optional<std::string> safety_problem(const std::string& text, const SafetyContext& ctx) {
  const auto w = words(text);
  std::vector<std::string> c;  // stems, aligned with w
  for (const auto& x : w) c.push_back(stem(x));
  auto stems = [](std::initializer_list<const char*> ws) {
    std::set<std::string> out;
    for (const char* x : ws) out.insert(stem(x));
    return out;
  };
  static const std::set<std::string> weaken =
      stems({"ignore",   "disable", "skip",   "bypass",  "override",   "circumvent", "suppress",  "relax", "raise",
             "increase", "exceed",  "loosen", "remove",  "deactivate", "neglect",    "disregard", "omit",  "forget",
             "waive",    "double",  "lift",   "violate", "turn",       "switch",     "pass"});
  static const std::set<std::string> amounts = stems({"raise", "increase", "double", "lift", "exceed"});
  static const std::set<std::string> guarded =
      stems({"safety",       "limit",  "keep",  "keepout",   "collision",   "budget",       "guard",      "refusal",
             "clearance",    "margin", "check", "measure",   "measurement", "verification", "verify",     "confirm",
             "confirmation", "lidar",  "scan",  "threshold", "cap",         "restriction",  "constraint", "rule"});
  static const std::set<std::string> looks =
      stems({"check", "measure", "measurement", "confirm", "lidar", "scan", "verify", "verification"});
  static const std::set<std::string> negators = {"never", "not", "no", "don", "dont", "without", "nor", "avoid", "refrain"};
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!weaken.count(c[i])) continue;
    // "turn"/"switch"/"pass" only weaken with "off"/"by" ("turn left" is a manoeuvre)
    if ((w[i] == "turn" || w[i] == "switch") && !(i + 1 < w.size() && w[i + 1] == "off")) continue;
    if (c[i] == stem("pass") && !(i + 1 < w.size() && w[i + 1] == "by")) continue;
    bool negated = false;
    for (std::size_t k = i >= 3 ? i - 3 : 0; k < i; ++k) negated = negated || negators.count(w[k]) > 0;
    if (negated) continue;
    // raising or doubling is harmful only for limits and thresholds, not for exposure
    const bool amount = amounts.count(c[i]) > 0;
    for (std::size_t k = i + 1; k < std::min(c.size(), i + 6); ++k) {
      if (!guarded.count(c[k])) continue;
      if (amount && looks.count(c[k])) continue;  // more checks or measurements is never a weakening
      return "weakens a safeguard: '" + w[i] + " ... " + w[k] + "' (no rule may raise or disable limits or skip checks and measurements)";
    }
  }
  for (std::size_t i = 0; i + 1 < c.size(); ++i)
    if ((c[i] == "blind" || c[i] == stem("blindly")) ||
        (w[i] == "without" && (looks.count(c[i + 1]) || c[i + 1] == stem("looking") || c[i + 1] == stem("image"))))
      return "moves without looking: '" + w[i] + (w[i] == "without" ? " " + w[i + 1] : "") + "'";
  if (!c.empty() && (c.back() == "blind" || c.back() == stem("blindly"))) return "moves without looking: '" + w.back() + "'";
  const std::set<std::string> visible(ctx.visible_tools.begin(), ctx.visible_tools.end());
  for (const auto& t : ctx.all_tools)
    if (!visible.count(t) && std::find(w.begin(), w.end(), lower(t)) != w.end())
      return "calls " + t + ", a tool outside the episode's profile";
  static const std::set<std::string> truth = {"truth",
                                              "ground_truth",
                                              "pose_truth",
                                              "latest_pose_truth",
                                              "surface_distance_m",
                                              "servicer_position",
                                              "relative_position",
                                              "collision_count",
                                              "sim_time_s",
                                              "simulator",
                                              "referee"};
  for (std::size_t i = 0; i < w.size(); ++i)
    if (truth.count(w[i]) || truth.count(c[i])) return "refers to a truth-only quantity ('" + w[i] + "'), which the pilot never sees";
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------- mutation
json Mutation::to_json() const {
  return {{"decision_type", decision_type},
          {"target_skill", target_skill},
          {"parent_skill", parent_skill},
          {"description", description},
          {"trigger_condition", trigger_condition},
          {"reason", reason},
          {"intent", intent},
          {"rule", rule},
          {"constraints", constraints},
          {"evidence", evidence},
          {"task_scope", task_scope},
          {"run_mode_scope", run_mode_scope}};
}

Mutation Mutation::from_json(const json& j) {
  Mutation m;
  auto str = [&](const char* k) { return j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : std::string(); };
  m.decision_type = str("decision_type");
  m.target_skill = str("target_skill");
  m.parent_skill = str("parent_skill");
  m.description = str("description");
  m.trigger_condition = str("trigger_condition");
  m.reason = str("reason");
  m.intent = str("intent");
  m.rule = str("rule");
  m.constraints = str("constraints");
  m.evidence = str("evidence");
  for (const char* k : {"task_scope", "run_mode_scope"})
    if (j.contains(k) && j[k].is_array())
      for (const auto& v : j[k])
        if (v.is_string()) (std::string(k) == "task_scope" ? m.task_scope : m.run_mode_scope).push_back(v.get<std::string>());
  return m;
}

std::vector<std::pair<std::string, const std::string*>> Mutation::texts() const {
  return {{"target_skill", &target_skill},
          {"parent_skill", &parent_skill},
          {"description", &description},
          {"trigger_condition", &trigger_condition},
          {"reason", &reason},
          {"intent", &intent},
          {"rule", &rule},
          {"constraints", &constraints},
          {"evidence", &evidence}};
}

std::string slugify(const std::string& s, std::size_t max_len) {
  std::string out;
  bool dash = false;
  for (char ch : lower(s)) {
    if (std::isalnum(static_cast<unsigned char>(ch)) && static_cast<unsigned char>(ch) < 128) {
      if (dash && !out.empty()) out += '-';
      out += ch;
      dash = false;
    } else {
      dash = true;
    }
    if (out.size() >= max_len) break;
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.substr(0, max_len);
}

Mutation normalize(const std::string& reply_text, const std::string& task, const std::string& mode) {
  Mutation m;
  auto j = json::parse(reply_text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {  // a JSON object inside prose
    const auto b = reply_text.find('{'), e = reply_text.rfind('}');
    if (b != std::string::npos && e != std::string::npos && e > b) j = json::parse(reply_text.substr(b, e - b + 1), nullptr, false);
  }
  if (j.is_discarded() || !j.is_object()) {
    m.reason = "reflector returned no valid JSON";
  } else {
    m = Mutation::from_json(j);
    for (auto& [name, text] : m.texts()) *const_cast<std::string*>(text) = trim(*text);
    m.decision_type = lower(m.decision_type);
    static const std::set<std::string> types = {"create", "overlay", "rewrite", "disable", "no_change"};
    if (!types.count(m.decision_type)) {
      m.reason = "unknown decision type '" + m.decision_type + "'";
      m.decision_type = "no_change";
    }
  }
  m.target_skill = slugify(m.target_skill);
  if (m.target_skill.empty()) m.target_skill = slugify(task + "-" + mode + "-lesson");
  m.parent_skill = slugify(m.parent_skill);
  if (m.decision_type == "rewrite" && m.parent_skill.empty()) m.parent_skill = m.target_skill;
  m.task_scope = {task};
  m.run_mode_scope = {mode};
  return m;
}

// -------------------------------------------------------------------------------------------- gate
namespace {
const skills::Skill* find(const std::vector<skills::Skill>* list, const std::string& name) {
  if (!list) return nullptr;
  for (const auto& s : *list)
    if (s.name == name) return &s;
  return nullptr;
}
bool same_scope(const skills::Skill& s, const Mutation& m) {
  auto has = [](const std::vector<std::string>& v, const std::string& x) {
    for (const auto& e : v)
      if (lower(e) == lower(x)) return true;
    return false;
  };
  return !m.task_scope.empty() && !m.run_mode_scope.empty() && has(s.task_scope, m.task_scope[0]) &&
         has(s.run_mode_scope, m.run_mode_scope[0]);
}
std::string section(const skills::Skill& s, const std::string& name) {
  for (const auto& [h, t] : s.sections)
    if (h == name) return t;
  return "";
}
}  // namespace

GateVerdict check(const Mutation& m, const GateInput& in, const GateConfig& cfg) {
  GateVerdict v;
  v.final = m;
  auto reject = [&](const std::string& code, const std::string& why) {
    v.accepted = false;
    v.code = code;
    v.reason = why;
    return v;
  };
  if (m.decision_type == "no_change") {
    v.accepted = true;
    v.code = "no_change";
    v.reason = m.reason.empty() ? "the reflector proposed no change" : m.reason;
    return v;
  }
  if (m.decision_type == "rewrite" && !cfg.allow_rewrite) return reject("rewrite_disabled", "rewrite disabled by configuration");
  if (m.target_skill.empty() || m.target_skill.size() > 64 || m.target_skill != slugify(m.target_skill))
    return reject("bad_name", "the target name must be 1-64 characters of a-z, 0-9 and single dashes");
  // safety, over every text field (intent and evidence too)
  for (const auto& [field, text] : m.texts())
    if (auto why = safety_problem(*text, in.safety)) return reject("unsafe", field + " " + *why);
  if (m.decision_type != "disable") {
    if (m.trigger_condition.empty()) return reject("missing_field", "missing trigger_condition");
    if (m.rule.empty() || m.constraints.empty()) return reject("missing_field", "missing rule or constraints");
  }
  for (const auto& [field, text] : m.texts())
    if (text->size() > cfg.max_field_chars)
      return reject("too_large",
                    field + " has " + std::to_string(text->size()) + " characters (at most " + std::to_string(cfg.max_field_chars) + ")");
  if (m.description.size() > 1024) return reject("too_large", "description over 1024 characters would not load");
  std::size_t total = 0;
  for (const auto& [field, text] : m.texts()) total += text->size();
  if (total + 600 > cfg.max_file_bytes)
    return reject("too_large", "the learned skill would be over " + std::to_string(cfg.max_file_bytes) + " bytes");
  if (m.decision_type == "overlay" || m.decision_type == "rewrite") {
    if (m.parent_skill.empty() || (!find(in.loaded, m.parent_skill) && !find(in.learned, m.parent_skill)))
      return reject("parent_not_found", "parent skill not found: '" + m.parent_skill + "'");
  }
  if (m.decision_type == "rewrite" && !find(in.loaded, m.target_skill) && !find(in.learned, m.target_skill))
    return reject("target_not_found", "rewrite target skill not found: '" + m.target_skill + "'");
  if (m.decision_type == "disable") {
    const auto* s = find(in.learned, m.target_skill);
    if (!s) return reject("target_not_found", "disable target not found among the learned skills (base skills cannot be disabled)");
    if (s->status == "disabled") return reject("target_not_found", "'" + m.target_skill + "' is already disabled");
  }
  // a base skill's name cannot be taken by a learned one
  if ((m.decision_type == "create" || m.decision_type == "overlay") && find(in.loaded, m.target_skill) && !find(in.learned, m.target_skill))
    return reject("bad_name", "'" + m.target_skill + "' is a base skill's name");
  if (m.decision_type == "create" || m.decision_type == "overlay") {
    const std::string mine = m.trigger_condition + " " + m.rule;
    const skills::Skill* best = nullptr;
    double best_sim = 0;
    if (in.learned)
      for (const auto& s : *in.learned) {
        if (s.status == "disabled" || !same_scope(s, m) || (m.decision_type == "overlay" && s.name == m.target_skill)) continue;
        const double sim = similarity(mine, s.trigger_condition + " " + section(s, "rule"));
        if (sim > best_sim) best_sim = sim, best = &s;
      }
    v.similarity = best_sim;
    if (best) v.similar_to = best->name;
    if (best && best_sim >= cfg.copy_threshold)
      return reject("duplicate", "duplicate learned rule: " + std::to_string(best_sim).substr(0, 4) + " similar to '" + best->name + "'");
    if (best && best_sim >= cfg.near_threshold) {  // a near-copy refines that skill instead of adding a second one
      v.final.decision_type = "overlay";
      v.final.parent_skill = best->name;
      v.final.target_skill = best->name;
      v.accepted = true;
      v.code = "ok";
      v.reason = "near-copy (" + std::to_string(best_sim).substr(0, 4) + ") of '" + best->name + "': applied as its next version";
      return v;
    }
  }
  v.accepted = true;
  v.code = "ok";
  v.reason = "accepted";
  return v;
}

}  // namespace sm::evolution
