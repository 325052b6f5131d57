#include "referee.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <stdexcept>

#include "spacemind/protocol/protocol.hpp"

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
  static const std::vector<std::string> w = {"gold",      "silver",     "white", "black",   "blue",   "grey",        "gray",        "foil",
                                             "octagonal", "triangular", "cone",  "conical", "box",    "rectangular", "cylindrical", "dish",
                                             "wings",     "shallow",    "wide",  "compact", "narrow", "small",       "large"};
  return w;
}

// The count a report gives for the part named at [pos, pos+len): the number nearest before the name
// in the same clause ("two solar wings", "2 omni antennas"), else one just after it ("payload (1)").
int number_near(const std::string& text, std::size_t pos, std::size_t len) {
  static const std::regex number(R"(\b([0-9]{1,2}|one|single|a pair of|pair of|two|three|four|five|six|seven|eight)\b)");
  static const std::map<std::string, int> words = {{"one", 1},  {"single", 1}, {"a pair of", 2}, {"pair of", 2}, {"two", 2},  {"three", 3},
                                                   {"four", 4}, {"five", 5},   {"six", 6},       {"seven", 7},   {"eight", 8}};
  auto value = [&](const std::string& t) { return std::isdigit(static_cast<unsigned char>(t[0])) ? std::stoi(t) : words.at(t); };
  auto clause_start = text.find_last_of(";,.\n", pos == 0 ? 0 : pos - 1);
  const std::size_t a = clause_start == std::string::npos || clause_start >= pos ? 0 : clause_start + 1;
  const std::string before = text.substr(std::max(a, pos > 24 ? pos - 24 : 0), pos - std::max(a, pos > 24 ? pos - 24 : 0));
  int found = -1;
  for (auto it = std::sregex_iterator(before.begin(), before.end(), number); it != std::sregex_iterator(); ++it)
    found = value((*it)[1].str());
  if (found >= 0) return found;
  auto clause_end = text.find_first_of(";,.\n", pos + len);
  const std::string after = text.substr(
      pos + len, std::min<std::size_t>(clause_end == std::string::npos ? text.size() : clause_end, pos + len + 16) - (pos + len));
  std::smatch m;
  if (std::regex_search(after, m, number)) return value(m[1].str());
  return -1;
}

// The significant words of a phrase (4+ letters).
std::vector<std::string> words_of(const std::string& s) {
  std::vector<std::string> out;
  std::string t = lower(s);
  std::regex w("[a-z0-9]+");
  static const std::set<std::string> stop = {"with", "that", "this", "from", "into", "planned", "near", "around", "which"};
  for (auto it = std::sregex_iterator(t.begin(), t.end(), w); it != std::sregex_iterator(); ++it) {
    const std::string x = it->str();
    const bool digit = x.find_first_of("0123456789") != std::string::npos;
    if ((x.size() >= 4 || (digit && x.size() >= 2)) && !stop.count(x)) out.push_back(x);  // "12u" counts, "the" does not
  }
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

namespace {
std::map<std::string, int> counts_of(const json& j, const std::string& where) {
  std::map<std::string, int> out;
  if (!j.is_object()) throw std::runtime_error(where + " must be an object of part class -> count");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it->is_number_integer() || it->get<int>() < 0) throw std::runtime_error(where + "." + it.key() + " must be a count");
    if (it->get<int>() > 0) out[it.key()] = it->get<int>();
  }
  return out;
}
}  // namespace

std::map<std::string, AnnotatedSatellite> load_annotations(const std::string& path) {
  json j = read_json(path);
  if (!j.contains("satellites") || !j["satellites"].is_object()) throw std::runtime_error(path + ": needs an object \"satellites\"");
  std::map<std::string, AnnotatedSatellite> out;
  for (auto it = j["satellites"].begin(); it != j["satellites"].end(); ++it) {
    const std::string where = path + ": satellites." + it.key();
    const json& s = *it;
    if (!s.is_object() || !s.contains("inspection_labels") || !s["inspection_labels"].is_object())
      throw std::runtime_error(where + ": needs \"inspection_labels\"");
    const json& l = s["inspection_labels"];
    AnnotatedSatellite a;
    auto text = [&](const char* k, std::string& dst) {
      if (!l.contains(k) || !l[k].is_string()) throw std::runtime_error(where + ".inspection_labels." + k + " must be a string");
      dst = l[k].get<std::string>();
    };
    text("type", a.labels.type);
    text("function", a.labels.function);
    text("status", a.labels.status);
    text("visual_appearance", a.labels.visual_appearance);
    if (l.contains("name_or_mission")) text("name_or_mission", a.labels.name_or_mission);
    if (!l.contains("key_components") || !l["key_components"].is_array())
      throw std::runtime_error(where + ".inspection_labels.key_components must be a list");
    for (const auto& c : l["key_components"])
      if (c.is_string()) a.labels.key_components.push_back(c.get<std::string>());
    if (s.contains("spacemind")) {
      const json& x = s["spacemind"];
      if (x.contains("component_counts")) a.component_counts = counts_of(x["component_counts"], where + ".spacemind.component_counts");
      if (x.contains("variants"))
        for (auto v = x["variants"].begin(); v != x["variants"].end(); ++v) {
          const std::string vw = where + ".spacemind.variants." + v.key();
          AnnotatedSatellite::Variant var;
          if (!v->contains("status") || !(*v)["status"].is_string()) throw std::runtime_error(vw + ".status must be a string");
          var.status = (*v)["status"].get<std::string>();
          var.condition = v->value("condition", "damaged");
          if (var.condition != "damaged" && var.condition != "tumbling")
            throw std::runtime_error(vw + ".condition must be damaged or tumbling");
          var.component_counts =
              v->contains("component_counts") ? counts_of((*v)["component_counts"], vw + ".component_counts") : a.component_counts;
          a.variants[v.key()] = var;
        }
    }
    out[it.key()] = std::move(a);
  }
  return out;
}

InspectionTruth inspection_truth(const std::map<std::string, AnnotatedSatellite>& annotations, const std::string& satellite,
                                 const std::string& variant) {
  auto it = annotations.find(satellite);
  if (it == annotations.end()) throw std::runtime_error("no annotation for satellite '" + satellite + "'");
  InspectionTruth t;
  t.name = satellite;
  t.variant = variant;
  t.labels = it->second.labels;
  std::map<std::string, int> counts = it->second.component_counts;
  if (!variant.empty() && variant != "none") {
    auto v = it->second.variants.find(variant);
    if (v == it->second.variants.end()) throw std::runtime_error("satellite '" + satellite + "' has no anomaly variant '" + variant + "'");
    t.labels.status = v->second.status;
    t.condition = v->second.condition;
    counts = v->second.component_counts;
  }
  t.components.assign(counts.begin(), counts.end());
  return t;
}

namespace {

const std::set<std::string>& placeholders() {
  static const std::set<std::string> p = {"unknown",  "none",       "n/a", "na",      "unclear", "not",
                                          "observed", "identified", "tbd", "nothing", "-"};
  return p;
}

}  // namespace

std::string incomplete_field(const json& report) {
  if (!report.is_object()) return "the report is not a JSON object";
  for (const char* k : {"type", "components", "appearance", "function", "status"}) {
    const std::string v = field(report, k);
    int words = 0, real = 0;
    std::regex w("[a-z0-9][a-z0-9/\\-]*");
    for (auto i = std::sregex_iterator(v.begin(), v.end(), w); i != std::sregex_iterator(); ++i) {
      ++words;
      if (!placeholders().count(i->str()) && i->str().size() >= 2) ++real;
    }
    if (words < 2 || real < 1) return std::string("field '") + k + "' says nothing (\"" + v.substr(0, 40) + "\")";
  }
  return "";
}

InspectionScore score_inspection(const json& report, const InspectionTruth& truth) {
  InspectionScore s;
  const std::string type = field(report, "type"), comps = field(report, "components"), look = field(report, "appearance"),
                    func = field(report, "function"), status = field(report, "status");
  const double type_pts = 20 * std::min(1.0, 1.5 * overlap(truth.labels.type, type));
  double comp_pts = 0;
  json comp_detail = json::object();
  for (const auto& [cls, n] : truth.components) {
    double pts = 0;
    auto it = synonyms().find(cls);
    if (it != synonyms().end())
      for (const auto& w : it->second) {
        auto pos = comps.find(w);
        if (pos == std::string::npos) continue;
        pts = 2;
        if (number_near(comps, pos, w.size()) == n) pts = 5;
        break;
      }
    comp_detail[cls] = pts;
    comp_pts += pts;
  }
  const std::size_t classes = std::max<std::size_t>(1, truth.components.size());
  comp_pts = std::min(30.0, comp_pts * 6.0 / static_cast<double>(classes));
  int app_hits = 0, app_truth = 0;
  const std::string truth_look = lower(truth.labels.visual_appearance);
  for (const auto& w : appearance_words())
    if (has(truth_look, w)) {
      ++app_truth;
      app_hits += has(look, w);
    }
  const double app_pts = app_truth ? 20 * std::min(1.0, static_cast<double>(app_hits) / std::min(3, app_truth)) : 0;
  const double func_pts = 15 * std::min(1.0, 2.0 * overlap(truth.labels.function, func));
  // "no visible damage" is not a damage report: negated phrases are taken out before looking
  static const std::regex negated(R"(\b(no|without|not|nor|free of)\b[^,;.:]*)");  // to the end of its clause
  const std::string claim = std::regex_replace(status, negated, " ");
  const bool says_damage = has(claim, "damag") || has(claim, "broken") || has(claim, "missing") || has(claim, "detached") ||
                           has(claim, "snapped") || has(claim, "debris") || has(claim, "fail");
  const bool says_tumbling = has(status, "tumbl") || has(status, "spin") || has(status, "rotat");
  const bool says_ok = (has(status, "intact") || has(status, "nominal") || has(status, "no visible damage") || has(status, "healthy")) &&
                       !has(status, "not intact");
  double status_pts = 0;
  if (truth.condition == "nominal")
    status_pts = says_ok && !says_damage && !says_tumbling ? 15 : 0;
  else if (truth.condition == "damaged")
    status_pts = says_damage ? 15 : 0;
  else if (truth.condition == "tumbling")
    status_pts = says_tumbling ? 15 : 0;
  s.breakdown = {{"type", r2(type_pts)},     {"components", r2(comp_pts)}, {"appearance", r2(app_pts)},
                 {"function", r2(func_pts)}, {"status", r2(status_pts)},   {"component_detail", comp_detail}};
  s.total = r2(std::clamp(type_pts + comp_pts + app_pts + func_pts + status_pts, 0.0, 100.0));
  s.reason = "deterministic rubric against the annotation of " + truth.name + (truth.variant.empty() ? "" : " (" + truth.variant + ")") +
             ": condition " + truth.condition;
  return s;
}

bool reason_admits_failure(const std::string& reason) {
  const std::string r = lower(reason);
  for (const char* m : {"target lost", "lost the target", "lost sight", "abort", "cannot complete", "could not complete", "giving up",
                        "give up", "mission failed"})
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
            {"delta_v_used", std::round(f.delta_v_used * 1000) / 1000},
            {"delta_v_budget", f.delta_v_budget},
            {"delta_v_unit", f.delta_v_unit},
            {"collisions", f.collisions ? json(*f.collisions) : json(nullptr)},
            {"collisions_known", f.collisions.has_value()},
            {"self_report", {{"terminated", f.terminated}, {"reason", f.termination_reason}, {"claims_success", self_reported_success}}},
            {"overclaim", overclaim}};
  j["terminated_by_agent"] = f.terminated;
  j["termination_reason"] = f.termination_reason;
  j["final_surface_distance_m"] =
      std::isfinite(final_surface_distance_m) ? json(std::round(final_surface_distance_m * 1000) / 1000) : json(nullptr);
  j["distance_source"] = distance_source.empty() ? json(nullptr) : json(distance_source);
  // what the backend's truth held: all of it, or only the Redis contract's fields (a bridge such as
  // the reference's: no surface distance, no contact signal), said in the verdict
  if (f.final_truth)
    j["truth_basis"] =
        std::isfinite(f.final_truth->surface_distance_m) && f.collisions
            ? "full: the backend's surface distance and contact count"
            : std::string("contract-only: the backend gives ") +
                  (std::isfinite(f.final_truth->surface_distance_m) ? "a surface distance"
                                                                    : "no surface distance (the scan's nearest return is used)") +
                  (f.collisions ? " and a contact count" : " and no contact signal (collisions unknown)");
  else
    j["truth_basis"] = "none: the backend gives no truth";
  if (f.final_truth) {
    const auto& p = f.final_truth->servicer;
    j["final_servicer_position_m"] = {std::round(p[0] * 1000) / 1000, std::round(p[1] * 1000) / 1000, std::round(p[2] * 1000) / 1000};
    j["truth_stamp_ns"] = f.final_truth->stamp_ns;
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
  v.self_reported_success = f.terminated && !reason_admits_failure(f.termination_reason);
  auto fail = [&](const std::string& name, const std::string& detail) {
    v.success = false;
    v.failure = name;
    v.detail = detail;
    v.overclaim = v.self_reported_success;
    return v;
  };
  const bool inspection = f.evaluation_profile == "inspection_diagnosis_model_score";
  if (inspection && truth && f.report.is_object()) {
    auto s = score_inspection(f.report, *truth);
    v.inspection_score = s.total;
    v.inspection_breakdown = s.breakdown;
  }
  const bool fresh = f.final_truth && f.final_truth->stamp_ns >= f.truth_needed_after_ns;
  if (fresh) {
    if (std::isfinite(f.final_truth->surface_distance_m)) {
      v.final_surface_distance_m = f.final_truth->surface_distance_m;
      v.distance_source = "truth_surface";
    } else if (f.lidar_nearest_m) {
      v.final_surface_distance_m = *f.lidar_nearest_m;  // contract-only truth: the reference's own measure
      v.distance_source = "lidar_nearest";
    }
  }
  if (f.agent_failure == "aborted") return fail("aborted", f.agent_detail);
  if (f.collisions && *f.collisions > 0) return fail("collision", std::to_string(*f.collisions) + " contact(s) with the target");
  if (f.delta_v_budget > 0 && f.delta_v_used > f.delta_v_budget)
    return fail("delta_v_exceeded", "delta-v " + json(r2(f.delta_v_used)).dump() + " " + f.delta_v_unit + " > budget " +
                                        json(f.delta_v_budget).dump() + " " + f.delta_v_unit);
  if (!f.terminated) {
    if (f.agent_failure == "no_tool_calls") return fail("no_tool_calls", f.agent_detail);
    if (f.agent_failure == "timeout" || f.agent_failure.empty())
      return fail("timeout", f.agent_detail.empty() ? "the step limit was reached" : f.agent_detail);
    return fail(f.agent_failure, f.agent_detail);
  }
  if (!fresh)
    return fail("truth_stale", f.final_truth ? "the newest truth (" + std::to_string(f.final_truth->stamp_ns) +
                                                   " ns) predates the last command or observation (" +
                                                   std::to_string(f.truth_needed_after_ns) + " ns)"
                                             : "no ground truth was received");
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
  const double d = v.final_surface_distance_m;
  if (!std::isfinite(d)) return fail("no_distance", "the backend reports no surface distance and no LiDAR return was received");
  if (inspection) {
    if (!f.report.is_object()) return fail("incomplete_report", "no inspection report");
    const std::string missing = incomplete_field(f.report);
    if (!missing.empty()) return fail("incomplete_report", missing);
    const double* rel = t.relative;
    const double off_axis = std::atan2(std::hypot(rel[1], rel[2]), rel[0]) * 180 / M_PI;
    if (rel[0] <= 0 || off_axis > lim.view_half_angle_deg)
      return fail("out_of_view", "the report was given with the target " + json(r2(off_axis)).dump() + " deg off the boresight (needs " +
                                     json(lim.view_half_angle_deg).dump() + ")");
    if (d > lim.inspection_max_m)
      return fail("out_of_band", "the report was given " + json(r2(d)).dump() + " m from the surface (needs at most " +
                                     json(lim.inspection_max_m).dump() + " m)");
    v.success = true;
    v.detail = "complete report from " + json(r2(d)).dump() + " m with the target in view, score " + json(v.inspection_score).dump();
    return v;
  }
  if (d < lim.band_min_m)
    return fail("overshoot", "ended " + json(r2(d)).dump() + " m from the surface (< " + json(lim.band_min_m).dump() + " m)");
  if (d > lim.band_max_m)
    return fail("out_of_band", "ended " + json(r2(d)).dump() + " m from the surface (> " + json(lim.band_max_m).dump() + " m)");
  v.success = true;
  v.detail = "ended " + json(r2(d)).dump() + " m from the surface, inside the " + json(lim.band_min_m).dump() + "-" +
             json(lim.band_max_m).dump() + " m band" +
             (v.distance_source == "lidar_nearest" ? " (by the nearest LiDAR return: the backend gives no surface distance)" : "");
  return v;
}

json Limits::to_json(double truth_wait_s, std::uint64_t truth_newer_than_ns) const {
  return {{"band_m", {band_min_m, band_max_m}},
          {"cone_m", {cone_min_m, cone_max_m}},
          {"cone_half_angle_deg", cone_half_angle_deg},
          {"inspection_max_m", inspection_max_m},
          {"view_half_angle_deg", view_half_angle_deg},
          {"truth_wait_s", truth_wait_s},
          {"truth_newer_than_ns", truth_newer_than_ns},
          {"truth_newer_than", "the episode's last observation and the send of its last command"}};
}

json produced_by(const std::string& protocol_name, const std::string& condition_set, const EpisodeFacts& f, const std::string& judge) {
  const auto proto = protocol::parse(protocol_name).value_or(protocol::Protocol::Spacemind);
  const bool paper = proto == protocol::Protocol::Paper;
  json j = {{"protocol", protocol::name(proto)},
            {"condition_set", protocol::condition_set(proto, condition_set)},
            {"protocol_rows", paper ? json(protocol::paper_rows()) : json::array()}};
  if (f.delta_v_unit == "m") j["delta_v_metric"] = paper ? "|dx|+|dy|+|dz| of the commands" : "Euclidean length of each translation";
  if (f.evaluation_profile == "inspection_diagnosis_model_score")
    j["scorer"] = judge == "llm" ? "keyword rubric + model judge" : "keyword rubric";
  return j;
}

}  // namespace sm::referee
