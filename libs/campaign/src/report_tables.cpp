// The tables every campaign report has: the episodes, skill routing, overclaims and timing (report_parts.hpp).
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "report_parts.hpp"

namespace sm::campaign::report_parts {

// The campaign as a whole: episodes by state, success of those done.
void summary_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"summary", "Episodes", {"state", "episodes"}, {}, ""};
  std::map<std::string, std::size_t> by;
  for (const auto& r : rows) ++by[r.state];
  for (const char* s : {"done", "pending", "running", "infra_failed"}) t.rows.push_back({s, std::to_string(by[s])});
  const Cell all = cell(rows, [](const Row&) { return true; });
  t.rows.push_back({"success (of done)", frac(all.pass, all.n) + " (" + pct(all.pass, all.n) + ")"});
  t.note =
      "Infrastructure failures (a process that crashed, a backend that never answered) are retried and never counted as the model's "
      "failures.";
  out.tables.push_back(t);
}

// Skill routing agreement (section 4.3.3): does each episode get the skills its task declares?
void routing_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"routing",
          "Skill routing agreement (section 4.3.3)",
          {"task", "episodes", "task skill as intended", "skill set as intended", "fallback used", "intended"},
          {},
          ""};
  std::vector<std::string> tasks;
  for (const auto& r : rows)
    if (done(r) && std::find(tasks.begin(), tasks.end(), arg(r, "task")) == tasks.end()) tasks.push_back(arg(r, "task"));
  for (const auto& task : tasks) {
    std::vector<std::string> intended;
    if (ctx.manifest.contains("tasks") && ctx.manifest["tasks"].contains(task))
      intended = ctx.manifest["tasks"][task].value("fallback_skills", std::vector<std::string>{});
    std::size_t n = 0, task_ok = 0, set_ok = 0, fb = 0;
    for (const auto& r : rows) {
      if (!done(r) || arg(r, "task") != task || !r.summary.contains("route")) continue;
      ++n;
      const auto& route = r.summary["route"];
      const std::string ts = route.value("task_skill", "");
      std::set<std::string> helpers;
      for (const auto& h : route.value("helper_skills", nlohmann::json::array())) helpers.insert(h.get<std::string>());
      if (!intended.empty() && ts == intended[0]) ++task_ok;
      if (!intended.empty() && ts == intended[0] && helpers == std::set<std::string>(intended.begin() + 1, intended.end())) ++set_ok;
      if (route.value("fallback_used", false)) ++fb;
    }
    std::string in;
    for (const auto& s : intended) in += (in.empty() ? "" : " + ") + s;
    t.rows.push_back({task, std::to_string(n), frac(task_ok, n), frac(set_ok, n), std::to_string(fb), in});
  }
  t.note = "Intended: the task's declared skills in config/manifest.json. The paper reports 135/135 agreement.";
  out.tables.push_back(t);
}

// Overclaims per mode, and the campaign's timings.
void overclaim_and_timing_tables(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"overclaims",
          "Overclaims: the agent said it succeeded and geometry said it did not",
          {"mode", "episodes", "claims of success", "overclaims"},
          {},
          ""};
  for (const auto& mode : kModes) {
    std::size_t n = 0, claims = 0, over = 0;
    for (const auto& r : rows) {
      if (!done(r) || arg(r, "mode") != mode) continue;
      ++n;
      if (r.summary.contains("self_report") && r.summary["self_report"].value("claims_success", false)) ++claims;
      if (r.overclaim) ++over;
    }
    if (n) t.rows.push_back({mode, std::to_string(n), std::to_string(claims), std::to_string(over)});
  }
  out.tables.push_back(t);
  std::vector<double> wall, setup;
  double first = INFINITY, last = 0;
  std::size_t warm = 0, launches = 0;
  for (const auto& r : rows) {
    if (!done(r)) continue;
    if (r.timing.value("path", "") == "warm") ++warm;
    if (r.timing.value("launched", false)) ++launches;
    if (r.timing.contains("wall_s") && r.timing["wall_s"].is_number()) wall.push_back(r.timing["wall_s"].get<double>());
    if (r.timing.contains("setup_s") && r.timing["setup_s"].is_number()) setup.push_back(r.timing["setup_s"].get<double>());
    first = std::min(first, r.started_at), last = std::max(last, r.finished_at);
  }
  Table tm{"timing", "Timing", {"figure", "value"}, {}, ""};
  tm.rows.push_back({"episodes done", std::to_string(wall.size())});
  tm.rows.push_back({"of them warm (on a deployment that stayed up)", std::to_string(warm)});
  tm.rows.push_back({"deployment launches", std::to_string(launches)});
  tm.rows.push_back({"episode wall time, median (s)", fmt(median(wall), 2)});
  tm.rows.push_back({"episode wall time, p99 (s)", fmt(quantile(wall, 0.99), 2)});
  tm.rows.push_back({"per-episode set-up, median (s)", fmt(median(setup), 3)});
  tm.rows.push_back({"per-episode set-up, p99 (s)", fmt(quantile(setup, 0.99), 3)});
  tm.rows.push_back(
      {"episodes per minute (first start to last end)", wall.empty() || last <= first ? "-" : fmt(60.0 * wall.size() / (last - first), 1)});
  tm.note =
      "Set-up: from starting the episode (cold: launching its deployment; warm: its begin, a relaunch included) to the end "
      "of its first step, less that step's model call.";
  out.tables.push_back(tm);
}

}  // namespace sm::campaign::report_parts
