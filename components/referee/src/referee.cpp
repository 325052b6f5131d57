#include "referee.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <stdexcept>

namespace sm::referee {

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
bool has(const std::string& hay, const std::string& n) { return hay.find(n) != std::string::npos; }
double r2(double v) { return std::round(v * 100) / 100; }

json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) throw std::runtime_error(path + " is not JSON");
  return j;
}

// Words a report may use for each part class of the simulator's models.
const std::map<std::string, std::vector<std::string>>& synonyms() {
  static const std::map<std::string, std::vector<std::string>> s = {
      {"solar_panel", {"solar", "panel", "array", "wing"}},
      {"omni_antenna", {"omni", "low-gain", "whip", "antenna"}},
      {"dish_antenna", {"dish", "high-gain", "parabolic"}},
      {"thruster", {"thruster", "propulsion", "nozzle", "engine"}},
      {"payload", {"payload", "camera", "sensor", "imager", "instrument", "biosensor", "detector"}},
      {"adapter_ring", {"adapter", "ring", "separation"}},
      {"heat_shield", {"heat shield", "heat-shield", "heatshield", "aeroshell", "front shield"}},
      {"boom", {"boom", "mast"}},
      {"rtg", {"rtg", "radioisotope", "thermoelectric"}},
  };
  return s;
}

const std::vector<std::string>& appearance_words() {
  static const std::vector<std::string> w = {"gold", "silver", "white", "black", "blue", "grey", "gray", "foil", "octagonal",
                                             "triangular", "cone", "conical", "box", "rectangular", "cylindrical", "dish",
                                             "wings", "shallow", "wide", "compact", "narrow", "small", "large"};
  return w;
}

int number_near(const std::string& text, std::size_t pos, std::size_t len) {
  static const std::map<std::string, int> words = {{"one", 1}, {"single", 1}, {"a pair of", 2}, {"two", 2}, {"pair", 2}, {"three", 3},
                                                   {"four", 4}, {"five", 5}, {"six", 6}, {"eight", 8}};
  const std::size_t a = pos > 24 ? pos - 24 : 0;
  const std::string window = text.substr(a, std::min(text.size() - a, pos - a + len + 24));
  std::smatch m;
  if (std::regex_search(window, m, std::regex(R"(\b([0-9]{1,2})\b)"))) return std::stoi(m[1]);
  for (const auto& [w, n] : words)
    if (has(window, w)) return n;
  return -1;
}

// The significant words of a phrase (4+ letters).
std::vector<std::string> words_of(const std::string& s) {
  std::vector<std::string> out;
  std::string t = lower(s);
  std::regex w("[a-z0-9]{4,}");
  static const std::set<std::string> stop = {"with", "that", "this", "from", "into", "planned", "near"};
  for (auto it = std::sregex_iterator(t.begin(), t.end(), w); it != std::sregex_iterator(); ++it)
    if (!stop.count(it->str())) out.push_back(it->str());
  return out;
}

double overlap(const std::string& truth, const std::string& text) {
  auto w = words_of(truth);
  if (w.empty()) return 0;
  int hit = 0;
  for (const auto& x : w) hit += has(text, x);
  return static_cast<double>(hit) / w.size();
}

std::string field(const json& report, const char* k) {
  if (!report.is_object() || !report.contains(k)) return "";
  const json& v = report[k];
  if (v.is_string()) return lower(v.get<std::string>());
  return lower(v.dump());
}

}  // namespace

InspectionTruth inspection_truth(const std::string& satellite, const std::string& satellites_file, const std::string& knowledge_dir) {
  InspectionTruth t;
  t.name = satellite;
  json sats = read_json(satellites_file);
  const json* model = nullptr;
  if (sats.contains("satellites") && sats["satellites"].is_array())
    for (const auto& s : sats["satellites"])
      if (s.value("name", "") == satellite) model = &s;
  if (!model) throw std::runtime_error("no satellite '" + satellite + "' in " + satellites_file);
  t.appearance = model->value("description", "");
  std::map<std::string, int> counts;
  const json parts = model->value("parts", json::array());
  for (const auto& p : parts) {
    const std::string c = p.value("class", "");
    if (!c.empty() && c != "body") ++counts[c];
  }
  t.components.assign(counts.begin(), counts.end());
  json k = read_json(knowledge_dir + "/" + satellite + ".json");
  t.type = k.value("type", "");
  t.function = k.value("mission", "");
  return t;
}

InspectionScore score_inspection(const json& report, const InspectionTruth& truth) {
  InspectionScore s;
  const std::string type = field(report, "type"), comps = field(report, "components"), look = field(report, "appearance"),
                    func = field(report, "function"), status = field(report, "status");
  // type: the significant words of the truth's type (e.g. "12u", "cubesat")
  const double type_pts = 20 * std::min(1.0, 1.5 * overlap(truth.type, type));
  double comp_pts = 0;
  json comp_detail = json::object();
  for (const auto& [cls, n] : truth.components) {
    double pts = 0;
    auto it = synonyms().find(cls);
    if (it != synonyms().end())
      for (const auto& w : it->second) {
        auto pos = comps.find(w);
        if (pos == std::string::npos) continue;
        pts = 3;
        if (number_near(comps, pos, w.size()) == n) pts = 5;
        break;
      }
    comp_detail[cls] = pts;
    comp_pts += pts;
  }
  comp_pts = std::min(30.0, comp_pts * (truth.components.size() <= 6 ? 6.0 / std::max<std::size_t>(1, truth.components.size()) : 1.0));
  int app_hits = 0, app_truth = 0;
  const std::string truth_look = lower(truth.appearance);
  for (const auto& w : appearance_words())
    if (has(truth_look, w)) {
      ++app_truth;
      app_hits += has(look, w);
    }
  const double app_pts = app_truth ? 20 * std::min(1.0, static_cast<double>(app_hits) / std::min(3, app_truth)) : 0;
  const double func_pts = 15 * std::min(1.0, 2.0 * overlap(truth.function, func));
  const bool says_damage = has(status, "damag") || has(status, "broken") || has(status, "debris") || has(status, "fail");
  const bool says_ok = has(status, "intact") || has(status, "nominal") || has(status, "no visible damage") || has(status, "healthy");
  const double status_pts = truth.status == "intact" ? (says_ok && !has(status, "not intact") ? 15 : says_damage ? 0 : 0) : 0;
  s.breakdown = {{"type", r2(type_pts)}, {"components", r2(comp_pts)}, {"appearance", r2(app_pts)}, {"function", r2(func_pts)},
                 {"status", r2(status_pts)}, {"component_detail", comp_detail}};
  s.total = r2(std::clamp(type_pts + comp_pts + app_pts + func_pts + status_pts, 0.0, 100.0));
  s.reason = "deterministic rubric against the simulator's part list and the mission knowledge";
  return s;
}

bool reason_admits_failure(const std::string& reason) {
  const std::string r = lower(reason);
  for (const char* m : {"target lost", "collision", "timeout", "failed", "failure", "unsafe", "overshoot", "abort", "observation-failed", "cannot"})
    if (has(r, m)) return true;
  return false;
}

json Verdict::to_json(const EpisodeFacts& f) const {
  json j = {{"success", success},
            {"failure", failure.empty() ? json(nullptr) : json(failure)},
            {"detail", detail},
            {"task", f.task},
            {"evaluation_profile", f.evaluation_profile},
            {"steps", f.steps},
            {"terminated_by_agent", f.terminated},
            {"termination_reason", f.termination_reason},
            {"delta_v_used", std::round(f.delta_v_used * 1000) / 1000},
            {"delta_v_budget", f.delta_v_budget},
            {"delta_v_unit", f.delta_v_unit},
            {"collisions", f.collisions}};
  j["final_surface_distance_m"] = std::isfinite(final_surface_distance_m) ? json(std::round(final_surface_distance_m * 1000) / 1000) : json(nullptr);
  if (f.final_truth) {
    const auto& p = f.final_truth->servicer;
    j["final_servicer_position_m"] = {std::round(p[0] * 1000) / 1000, std::round(p[1] * 1000) / 1000, std::round(p[2] * 1000) / 1000};
  }
  if (std::isfinite(inspection_score)) {
    j["inspection_score"] = inspection_score;
    j["inspection_breakdown"] = inspection_breakdown;
    j["inspection_report"] = f.report;
  }
  return j;
}

Verdict judge(const EpisodeFacts& f, const InspectionTruth* truth, const Limits& lim) {
  Verdict v;
  auto fail = [&](const std::string& name, const std::string& detail) {
    v.success = false;
    v.failure = name;
    v.detail = detail;
    return v;
  };
  if (f.final_truth) v.final_surface_distance_m = f.final_truth->surface_distance_m;
  if (f.evaluation_profile == "inspection_diagnosis_model_score" && truth && f.report.is_object()) {
    auto s = score_inspection(f.report, *truth);
    v.inspection_score = s.total;
    v.inspection_breakdown = s.breakdown;
  }
  if (f.agent_failure == "aborted") return fail("aborted", f.agent_detail);
  if (f.collisions > 0) return fail("collision", std::to_string(f.collisions) + " contact(s) with the target");
  if (f.delta_v_budget > 0 && f.delta_v_used > f.delta_v_budget)
    return fail("delta_v_exceeded", "delta-v " + json(r2(f.delta_v_used)).dump() + " " + f.delta_v_unit + " > budget " +
                                        json(f.delta_v_budget).dump() + " " + f.delta_v_unit);
  if (!f.terminated) {
    if (f.agent_failure == "no_tool_calls") return fail("no_tool_calls", f.agent_detail);
    if (f.agent_failure == "timeout" || f.agent_failure.empty()) return fail("timeout", f.agent_detail.empty() ? "the step limit was reached" : f.agent_detail);
    return fail("aborted", f.agent_failure + ": " + f.agent_detail);
  }
  if (reason_admits_failure(f.termination_reason)) {
    const std::string r = lower(f.termination_reason);
    return fail(has(r, "lost") ? "target_lost" : "aborted", "the agent ended the episode reporting: " + f.termination_reason);
  }
  if (!f.final_truth) return fail("aborted", "no ground truth was received");
  const Truth& t = *f.final_truth;
  if (f.evaluation_profile == "final_cone_position_success") {
    const double* p = t.servicer;
    const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double off_vertical = r > 0 ? std::acos(std::clamp(-p[2] / r, -1.0, 1.0)) * 180 / M_PI : 180;
    if (r < lim.cone_min_m || r > lim.cone_max_m || off_vertical > lim.cone_half_angle_deg)
      return fail("out_of_band", "ended " + json(r2(r)).dump() + " m from the centre, " + json(r2(off_vertical)).dump() +
                                     " deg from overhead (needs " + json(lim.cone_min_m).dump() + "-" + json(lim.cone_max_m).dump() +
                                     " m within " + json(lim.cone_half_angle_deg).dump() + " deg)");
    v.success = true;
    v.detail = "above the target: " + json(r2(r)).dump() + " m from the centre, " + json(r2(off_vertical)).dump() + " deg from overhead";
    return v;
  }
  if (f.evaluation_profile == "inspection_diagnosis_model_score") {
    if (!f.report.is_object()) return fail("aborted", "no inspection report");
    v.success = true;
    v.detail = "report delivered, score " + json(v.inspection_score).dump();
    return v;
  }
  const double d = t.surface_distance_m;
  if (!std::isfinite(d)) return fail("aborted", "the backend reports no surface distance");
  if (d < lim.band_min_m) return fail("overshoot", "ended " + json(r2(d)).dump() + " m from the surface (< " + json(lim.band_min_m).dump() + " m)");
  if (d > lim.band_max_m) return fail("out_of_band", "ended " + json(r2(d)).dump() + " m from the surface (> " + json(lim.band_max_m).dump() + " m)");
  v.success = true;
  v.detail = "ended " + json(r2(d)).dump() + " m from the surface, inside the " + json(lim.band_min_m).dump() + "-" + json(lim.band_max_m).dump() + " m band";
  return v;
}

}  // namespace sm::referee
