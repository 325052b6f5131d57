// The reference's benchmark summary, from the database (issue 25 item 5): per model, task family,
// tool profile and protocol, the outcome rates, the mean calls per episode by kind, skill reuse
// and the learning measures over the group's episodes in campaign order.
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "report_parts.hpp"

namespace sm::campaign {

namespace {

// The reference's sensing tools; set_position and set_attitude are the motions.
const std::set<std::string> kSensing = {"lidar_info", "image_bright", "part_segmentation",   "knowledge_base",  "image_zoom",
                                        "image_crop", "set_exposure", "component_detection", "visibility_score"};

std::string family_of(const std::string& task) {
  const std::string t = task.rfind("lab-", 0) == 0 ? task.substr(4) : task;
  if (t.find("rendezvous") != std::string::npos) return "rendezvous";
  if (t.find("search") != std::string::npos) return "search";
  if (t.find("inspection") != std::string::npos) return "inspection";
  if (t.find("fly-around") != std::string::npos) return "fly-around";
  return t;
}

double mean(const std::vector<double>& v, std::size_t from, std::size_t to) {
  if (to <= from) return NAN;
  double s = 0;
  for (std::size_t i = from; i < to; ++i) s += v[i];
  return s / static_cast<double>(to - from);
}

}  // namespace

LearningMeasures learning_measures(const std::vector<double>& successes) {
  LearningMeasures m;
  const std::size_t n = successes.size();
  if (n == 0) return m;
  m.gain = n >= 2 ? mean(successes, n / 2, n) - mean(successes, 0, n / 2) : NAN;
  double running = 0, auc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    running += successes[i];
    auc += running / static_cast<double>(i + 1);
  }
  m.auc = auc / static_cast<double>(n);
  const std::size_t w = n >= 10 ? 5 : n / 2;
  m.last_minus_first = w ? mean(successes, n - w, n) - mean(successes, 0, w) : NAN;
  return m;
}

namespace report_parts {

void aggregates_table(const ReportInputs& ctx, Report& out) {
  using Key = std::tuple<std::string, std::string, std::string, std::string>;  // model, family, profile, protocol
  std::map<Key, std::vector<const Row*>> groups;
  for (const auto& r : ctx.rows)
    if (done(r))
      groups[{model_label(r.summary), family_of(arg(r, "task")), r.tool_profile.empty() ? arg(r, "tool_profile") : r.tool_profile,
              r.protocol.empty() ? "spacemind (not recorded)" : r.protocol}]
          .push_back(&r);
  Table t{"aggregates",
          "Benchmark summary (the reference's measures)",
          {"model", "task family", "profile", "protocol", "runs", "success", "collision", "overshoot", "target lost", "steps", "tool calls",
           "sensing", "motion", "sensing:motion", "skill reuse", "learning gain", "AUC", "last5-first5"},
          {},
          ""};
  for (auto& [key, rs] : groups) {
    std::sort(rs.begin(), rs.end(), [](const Row* a, const Row* b) { return a->order < b->order; });
    std::size_t succ = 0, coll = 0, over = 0, lost = 0, reused = 0;
    double steps = 0, tools = 0, sensing = 0, motion = 0;
    std::vector<double> curve;
    for (const Row* r : rs) {
      succ += ok(*r), coll += r->failure == "collision", over += r->failure == "overshoot", lost += r->failure == "target_lost";
      reused += r->summary.contains("learned_skills") && !r->summary["learned_skills"].empty();
      steps += r->steps_taken;
      const nlohmann::json by_tool = r->steps.value("tools", nlohmann::json::object());  // a copy: items() of a temporary dangles
      for (const auto& [tool, n] : by_tool.items()) {
        if (tool == "(no action)") continue;
        tools += n.get<double>();
        if (kSensing.count(tool)) sensing += n.get<double>();
        if (tool == "set_position" || tool == "set_attitude") motion += n.get<double>();
      }
      curve.push_back(ok(*r) ? 1.0 : 0.0);
    }
    const double n = static_cast<double>(rs.size());
    const LearningMeasures lm = learning_measures(curve);
    t.rows.push_back({std::get<0>(key), std::get<1>(key), std::get<2>(key), std::get<3>(key), std::to_string(rs.size()),
                      pct(succ, rs.size()), pct(coll, rs.size()), pct(over, rs.size()), pct(lost, rs.size()), fmt(steps / n, 1),
                      fmt(tools / n, 1), fmt(sensing / n, 1), fmt(motion / n, 1), motion > 0 ? fmt(sensing / motion, 2) : "-",
                      pct(reused, rs.size()), fmt(lm.gain, 2), fmt(lm.auc, 2), fmt(lm.last_minus_first, 2)});
  }
  t.note =
      "Per model, task family, tool profile and protocol; calls are means per episode (sensing: lidar_info, image_bright, "
      "part_segmentation, knowledge_base, image_zoom, image_crop, set_exposure; motion: set_position, set_attitude). Skill reuse: "
      "episodes that applied a learned skill. Learning, over the group's episodes in campaign order: gain = second half's success "
      "minus the first's, AUC = mean of the running success rate, last5-first5 = the last five's minus the first five's (halves "
      "under ten runs).";
  out.tables.push_back(t);
}

}  // namespace report_parts
}  // namespace sm::campaign
