// The report's parts, private to libs/campaign: the cell arithmetic the tables share, what every
// table is made from, and one function per table (report_tables.cpp: the campaign's own tables;
// paper_tables.cpp: the paper's, by the campaign's layout).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/campaign/report.hpp"
#include "spacemind/skills/modes.hpp"

namespace sm::campaign::report_parts {

inline std::string fmt(double v, int dp) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", dp, v);
  return b;
}
inline std::string pct(std::size_t k, std::size_t n) { return n == 0 ? "-" : fmt(100.0 * k / n, 0) + "%"; }
inline std::string frac(std::size_t k, std::size_t n) { return n == 0 ? "-" : std::to_string(k) + "/" + std::to_string(n); }

inline const std::vector<std::string>& kModes = skills::reasoning_modes();
inline const std::vector<std::string> kConds = {"C1", "C2", "C3"};
inline constexpr const char* kRndz = "rendezvous-hold-front";
inline constexpr const char* kSearch = "search-then-approach";
inline constexpr const char* kInsp = "inspection-diagnosis";

inline std::string arg(const Row& r, const char* k) {
  return r.args.contains(k) && r.args[k].is_string() ? r.args[k].get<std::string>() : "";
}
inline bool done(const Row& r) { return r.state == "done"; }
inline bool ok(const Row& r) { return done(r) && r.success.value_or(false); }

struct Cell {
  std::size_t n = 0, pass = 0;
  double score_sum = 0, dist_sum = 0, steps_sum = 0;
  std::size_t scored = 0, dist_n = 0;
  void add(const Row& r) {
    if (!done(r)) return;
    ++n;
    if (ok(r)) {
      ++pass;
      if (r.distance_m) dist_sum += *r.distance_m, ++dist_n;
    }
    steps_sum += r.steps_taken;
    if (r.inspection_score) score_sum += *r.inspection_score, ++scored;
  }
  double score() const { return scored ? score_sum / scored : NAN; }
  double dist() const { return dist_n ? dist_sum / dist_n : NAN; }
};

template <class Pred>
Cell cell(const std::vector<Row>& rows, Pred p) {
  Cell c;
  for (const auto& r : rows)
    if (p(r)) c.add(r);
  return c;
}

inline double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0))];
}

// What every table is made from.
struct ReportInputs {
  const std::vector<Row>& rows;
  const nlohmann::json& manifest;
  const nlohmann::json& published;                       // campaigns/published/paper.json
  const std::vector<nlohmann::json>& reference_phase_e;  // the reference's stress results
  std::string model_label;                               // who produced our numbers
  std::string ours;                                      // "ours: <model_label>", the source column
  std::string paper_model;                               // the paper's model, its rows' source
};

// The campaign's own tables (report_tables.cpp), in every report.
void summary_table(const ReportInputs& c, Report& out);
void routing_table(const ReportInputs& c, Report& out);
void overclaim_and_timing_tables(const ReportInputs& c, Report& out);
void aggregates_table(const ReportInputs& c, Report& out);  // report_aggregates.cpp
// The paper's tables, one per layout (paper_tables.cpp).
void reasoning_table(const ReportInputs& c, Report& out);
void tools_table(const ReportInputs& c, Report& out);
void evolution_table(const ReportInputs& c, Report& out);
void lab_table(const ReportInputs& c, Report& out);
void stress_table(const ReportInputs& c, Report& out);

}  // namespace sm::campaign::report_parts
