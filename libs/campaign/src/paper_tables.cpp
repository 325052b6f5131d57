// The paper's tables and figures, one function per campaign layout (report_parts.hpp).
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "report_parts.hpp"

namespace sm::campaign::report_parts {

namespace {

// episodes of a task, in a mode ("" any) and a condition ("" any)
auto row_p(const char* task, const std::string& mode, const std::string& cond) {
  return [=](const Row& r) {
    return arg(r, "task") == task && (mode.empty() || arg(r, "mode") == mode) && (cond.empty() || arg(r, "condition") == cond);
  };
}

}  // namespace

// Table 5 and Fig. 3: the reasoning modes, navigation pass per condition, inspection mean score.
void reasoning_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"table5_reasoning", "Reasoning modes (Table 5): navigation pass per condition, inspection mean score", {}, {}, ""};
  t.header = {"mode",      "source",     "Rndz C1",  "Rndz C2",      "Rndz C3", "Rndz sub", "Search C1", "Search C2",
              "Search C3", "Search sub", "Nav pass", "Nav dist (m)", "Insp C1", "Insp C2",  "Insp C3",   "Insp avg"};
  const auto& pub = ctx.published.value("table5_reasoning", nlohmann::json::object()).value("rows", nlohmann::json::object());
  Plot fig{"fig3_pass_rate", "Navigation pass rate by initial condition (Fig. 3)", "initial condition", "pass rate", kConds, {}, 0, 1};
  for (const auto& mode : kModes) {
    std::vector<std::string> r = {mode, ctx.ours};
    std::size_t nav_pass = 0, nav_n = 0;
    double dist_sum = 0;
    std::size_t dist_n = 0;
    std::vector<double> curve;
    for (const char* task : {kRndz, kSearch}) {
      std::size_t sp = 0, sn = 0;
      for (const auto& c : kConds) {
        Cell x = cell(rows, row_p(task, mode, c));
        r.push_back(frac(x.pass, x.n));
        sp += x.pass, sn += x.n;
        dist_sum += x.dist_sum, dist_n += x.dist_n;
      }
      r.push_back(std::to_string(sp) + " (" + pct(sp, sn) + ")");
      nav_pass += sp, nav_n += sn;
    }
    for (const auto& c : kConds) {
      Cell a = cell(rows, row_p(kRndz, mode, c)), b = cell(rows, row_p(kSearch, mode, c));
      curve.push_back(a.n + b.n ? double(a.pass + b.pass) / double(a.n + b.n) : NAN);
    }
    r.push_back(frac(nav_pass, nav_n) + " (" + pct(nav_pass, nav_n) + ")");
    r.push_back(fmt(dist_n ? dist_sum / dist_n : NAN, 3));
    double isum = 0;
    int in = 0;
    for (const auto& c : kConds) {
      Cell x = cell(rows, row_p(kInsp, mode, c));
      r.push_back(fmt(x.score(), 1));
      if (std::isfinite(x.score())) isum += x.score(), ++in;
    }
    r.push_back(fmt(in ? isum / in : NAN, 1));
    t.rows.push_back(r);
    fig.series.emplace_back(mode + " (" + ctx.model_label + ")", curve);
    if (pub.contains(mode)) {
      const auto& p = pub[mode];
      std::vector<std::string> q = {mode, "paper: " + ctx.paper_model};
      int np = 0;
      std::vector<double> pcurve(3, 0.0);
      for (const char* k : {"rendezvous", "search"}) {
        int sp = 0;
        for (int i = 0; i < 3; ++i) {
          const int v = p[k][i].get<int>();
          q.push_back(std::to_string(v) + "/5");
          sp += v;
          pcurve[i] += v / 10.0;
        }
        q.push_back(std::to_string(sp) + " (" + pct(sp, 15) + ")");
        np += sp;
      }
      q.push_back(frac(np, 30) + " (" + pct(np, 30) + ")");
      q.push_back(fmt(p.value("nav_distance_m", NAN), 3));
      double s = 0;
      for (int i = 0; i < 3; ++i) q.push_back(fmt(p["inspection"][i].get<double>(), 1)), s += p["inspection"][i].get<double>();
      q.push_back(fmt(s / 3, 1));
      t.rows.push_back(q);
      fig.series.emplace_back(mode + " (paper)", pcurve);
    }
  }
  t.note = "Cells are pass/episodes; 'Nav dist' is the mean final surface distance of the successful navigation episodes.";
  out.tables.push_back(t);
  out.plots.push_back(fig);
}

// Table 4: the tool profiles.
void tools_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"table4_tools",
          "Tool profiles (Table 4)",
          {"tool profile", "source", "Rndz dist (m)", "Rndz steps", "Search dist (m)", "Search steps", "Nav pass", "Insp score"},
          {},
          ""};
  const auto& pub = ctx.published.value("table4_tools", nlohmann::json::object()).value("rows", nlohmann::json::object());
  std::vector<std::string> profiles;
  for (const auto& r : rows)
    if (std::find(profiles.begin(), profiles.end(), arg(r, "tool_profile")) == profiles.end()) profiles.push_back(arg(r, "tool_profile"));
  for (const auto& prof : profiles) {
    std::vector<std::string> line = {prof, ctx.ours};
    std::size_t np = 0, nn = 0;
    for (const char* task : {kRndz, kSearch}) {
      Cell c = cell(rows, [&](const Row& r) { return arg(r, "tool_profile") == prof && arg(r, "task") == task; });
      if (c.n == 0)
        line.push_back("-"), line.push_back("-");
      else if (c.pass == 0)
        line.push_back("FAIL"), line.push_back("FAIL");
      else
        line.push_back(fmt(c.dist(), 3)), line.push_back(fmt(c.steps_sum / c.n, 0));
      np += c.pass, nn += c.n;
    }
    line.push_back(frac(np, nn));
    Cell ic = cell(rows, [&](const Row& r) { return arg(r, "tool_profile") == prof && arg(r, "task") == kInsp; });
    line.push_back(fmt(ic.score(), 1));
    t.rows.push_back(line);
    if (pub.contains(prof)) {
      const auto& p = pub[prof];
      std::vector<std::string> q = {prof, "paper: " + ctx.paper_model};
      for (const char* k : {"rendezvous", "search"}) {
        if (p[k].is_null())
          q.push_back("FAIL"), q.push_back("FAIL");
        else
          q.push_back(fmt(p[k]["distance_m"].get<double>(), 3)), q.push_back(std::to_string(p[k]["steps"].get<int>()));
      }
      q.push_back(std::to_string(p["nav_pass"][0].get<int>()) + "/" + std::to_string(p["nav_pass"][1].get<int>()));
      q.push_back(fmt(p["inspection"].get<double>(), 1));
      t.rows.push_back(q);
    }
  }
  out.tables.push_back(t);
}

// Table 6 and Fig. 4: self-evolution per group and round.
void evolution_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"table6_evolution", "Self-evolution (Table 6): per group and round", {"group", "satellite", "task", "condition"}, {}, ""};
  int max_round = 0;
  for (const auto& r : rows) max_round = std::max(max_round, r.round);
  for (int i = 1; i <= max_round; ++i) t.header.push_back("round " + std::to_string(i));
  t.header.push_back("ours: baseline (round 1)");
  t.header.push_back("ours: best after");
  t.header.push_back("ours: verdict");
  t.header.push_back("paper baseline");
  t.header.push_back("paper best");
  const auto& pub = ctx.published.value("table6_evolution", nlohmann::json::object()).value("rows", nlohmann::json::object());
  Plot fig{"fig4_rounds",
           "Per-round results (Fig. 4): success (navigation) or score/100 (inspection)",
           "round",
           "success or score/100",
           {},
           {},
           0,
           1};
  for (int i = 1; i <= max_round; ++i) fig.x.push_back(std::to_string(i));
  std::vector<std::string> groups;
  for (const auto& r : rows)
    if (std::find(groups.begin(), groups.end(), r.group) == groups.end()) groups.push_back(r.group);
  for (const auto& g : groups) {
    std::vector<std::string> line = {g};
    const Row* first = nullptr;
    for (const auto& r : rows)
      if (r.group == g) first = first ? first : &r;
    line.push_back(arg(*first, "satellite"));
    line.push_back(arg(*first, "task"));
    line.push_back(arg(*first, "condition"));
    std::vector<double> curve;
    for (int i = 1; i <= max_round; ++i) {
      const Row* x = nullptr;
      for (const auto& r : rows)
        if (r.group == g && r.round == i) x = &r;
      if (!x || !done(*x))
        line.push_back("-"), curve.push_back(NAN);
      else if (x->inspection_score)
        line.push_back(fmt(*x->inspection_score, 1) + " pt"), curve.push_back(*x->inspection_score / 100);
      else
        line.push_back(ok(*x) ? "OK " + fmt(x->distance_m.value_or(NAN), 3) + " m, " + std::to_string(x->steps_taken) + " st"
                              : "FAIL " + std::to_string(x->steps_taken) + " st"),
            curve.push_back(ok(*x) ? 1 : 0);
    }
    // ours: round 1 against the best later round (success first, then score), and what changed
    const std::size_t base_col = 4;  // round 1's cell
    double best = NAN;
    std::size_t best_col = 0;
    for (std::size_t i = 1; i < curve.size(); ++i)
      if (!std::isnan(curve[i]) && (std::isnan(best) || curve[i] > best)) best = curve[i], best_col = base_col + i;
    line.push_back(curve.empty() || std::isnan(curve[0]) ? "-" : line[base_col]);
    line.push_back(best_col ? line[best_col] : "-");
    line.push_back(curve.empty() || std::isnan(curve[0]) || std::isnan(best) ? "-"
                   : best > curve[0] + 1e-9                                  ? "improved"
                   : best < curve[0] - 1e-9                                  ? "worse"
                                                                             : "same");
    line.push_back(pub.contains(g) ? pub[g].value("baseline", "") : "-");
    line.push_back(pub.contains(g) ? pub[g].value("best", "") : "-");
    t.rows.push_back(line);
    fig.series.emplace_back(g, curve);
  }
  out.tables.push_back(t);
  out.plots.push_back(fig);
}

// Table 7: the lab, with who judged.
void lab_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{
      "table7_lab",
      "Lab (Table 7)",
      {"satellite", "source", "Rndz pass", "Rndz runs", "Rndz rate", "Search pass", "Search runs", "Search rate", "Insp avg", "Insp runs"},
      {},
      ""};
  const auto& pub = ctx.published.value("table7_lab", nlohmann::json::object()).value("rows", nlohmann::json::object());
  std::vector<std::string> sats;
  for (const auto& r : rows)
    if (std::find(sats.begin(), sats.end(), arg(r, "satellite")) == sats.end()) sats.push_back(arg(r, "satellite"));
  for (const auto& s : sats) {
    std::vector<std::string> line = {s, ctx.ours};
    for (const char* kind : {"rendezvous", "search"}) {
      Cell c = cell(rows, [&](const Row& r) { return arg(r, "satellite") == s && arg(r, "task").find(kind) != std::string::npos; });
      line.push_back(std::to_string(c.pass)), line.push_back(std::to_string(c.n)), line.push_back(pct(c.pass, c.n));
    }
    Cell ic = cell(rows, [&](const Row& r) { return arg(r, "satellite") == s && arg(r, "task").find("inspection") != std::string::npos; });
    line.push_back(fmt(ic.score(), 1)), line.push_back(std::to_string(ic.n));
    t.rows.push_back(line);
    if (pub.contains(s)) {
      const auto& p = pub[s];
      t.rows.push_back({s, "paper: " + ctx.paper_model, std::to_string(p["rendezvous"][0].get<int>()),
                        std::to_string(p["rendezvous"][1].get<int>()), pct(p["rendezvous"][0].get<int>(), p["rendezvous"][1].get<int>()),
                        std::to_string(p["search"][0].get<int>()), std::to_string(p["search"][1].get<int>()),
                        pct(p["search"][0].get<int>(), p["search"][1].get<int>()), fmt(p["inspection"][0].get<double>(), 1),
                        std::to_string(static_cast<int>(p["inspection"][1].get<double>()))});
    }
  }
  // who judged: in the lab an operator (a person, or a rehearsal's script), never hidden truth
  std::size_t by_operator = 0, scripted = 0, judged = 0;
  for (const auto& r : rows) {
    if (!done(r)) continue;
    ++judged;
    if (r.verdict_source == "operator") {
      ++by_operator;
      if (r.summary.value("operator", std::string()).find("scripted") != std::string::npos) ++scripted;
    }
  }
  t.note = "Verdicts: " + std::to_string(by_operator) + " of " + std::to_string(judged) + " entered by an operator" +
           (scripted ? " (" + std::to_string(scripted) + " by a scripted operator on the emulator: a rehearsal, not a robot)" : "") +
           (judged > by_operator ? "; " + std::to_string(judged - by_operator) + " by the referee or none" : "") + ".";
  out.tables.push_back(t);
}

// The stress scenarios beside the reference's phase E results.
void stress_table(const ReportInputs& ctx, Report& out) {
  const auto& rows = ctx.rows;
  Table t{"stress",
          "Stress scenarios (reference phase E)",
          {"scenario", "task", "mode", "ours: pass/episodes or mean score",
           "reference (" + std::string("qwen3-vl-235b") + "): pass/runs or mean score"},
          {},
          ""};
  std::vector<std::tuple<std::string, std::string, std::string>> keys;
  for (const auto& r : rows) {
    auto k = std::make_tuple(r.group, arg(r, "task"), arg(r, "mode"));
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  }
  for (const auto& key : keys) {
    // named references, not structured bindings: a lambda may not capture those before C++20 (clang)
    const std::string& g = std::get<0>(key);
    const std::string& task = std::get<1>(key);
    const std::string& mode = std::get<2>(key);
    Cell c = cell(rows, [&](const Row& r) { return r.group == g && arg(r, "task") == task && arg(r, "mode") == mode; });
    std::size_t rp = 0, rn = 0;
    double rs = 0;
    std::size_t rsn = 0;
    for (const auto& e : ctx.reference_phase_e) {
      std::string sc = e.value("scenario", "");
      if (sc == "E1" && e.value("rotation_rate_dps", 0.0) >= 1.0) sc = "E1R2";
      std::string m = e.value("mode", "");
      if (m == "world_model") m = "prospective";
      if (sc != g || e.value("task", "") != task || m != mode) continue;
      ++rn;
      if (e.value("success", false)) ++rp;
      if (e.contains("inspection_score") && e["inspection_score"].is_number()) rs += e["inspection_score"].get<double>(), ++rsn;
    }
    const bool insp = task == kInsp;
    t.rows.push_back({g, task, mode, insp ? fmt(c.score(), 1) + " (" + std::to_string(c.n) + ")" : frac(c.pass, c.n),
                      rn == 0 ? "-"
                      : insp  ? fmt(rsn ? rs / rsn : NAN, 1) + " (" + std::to_string(rn) + ")"
                              : frac(rp, rn)});
  }
  t.note =
      ctx.reference_phase_e.empty()
          ? "The reference's results were not found (set SPACEMIND_SHARED to the folder holding "
            "reference/data/config/phase_e_results.jsonl)."
          : "The reference's rows come from shared/reference/data/config/phase_e_results.jsonl (its world_model mode is our prospective).";
  out.tables.push_back(t);
}

}  // namespace sm::campaign::report_parts
