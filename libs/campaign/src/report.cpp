#include "spacemind/campaign/report.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "spacemind/skills/modes.hpp"

namespace sm::campaign {

namespace {

std::string fmt(double v, int dp) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", dp, v);
  return b;
}
std::string pct(std::size_t k, std::size_t n) { return n == 0 ? "-" : fmt(100.0 * k / n, 0) + "%"; }
std::string frac(std::size_t k, std::size_t n) { return n == 0 ? "-" : std::to_string(k) + "/" + std::to_string(n); }

const std::vector<std::string>& kModes = skills::reasoning_modes();
const std::vector<std::string> kConds = {"C1", "C2", "C3"};
const char* kRndz = "rendezvous-hold-front";
const char* kSearch = "search-then-approach";
const char* kInsp = "inspection-diagnosis";

std::string arg(const Row& r, const char* k) { return r.args.contains(k) && r.args[k].is_string() ? r.args[k].get<std::string>() : ""; }
bool done(const Row& r) { return r.state == "done"; }
bool ok(const Row& r) { return done(r) && r.success.value_or(false); }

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

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0))];
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

}  // namespace

std::string model_label(const nlohmann::json& s) {
  const std::string model = s.value("model", "");
  if (model == "standin") return "stand-in (rule-based, not a VLM)";
  const std::string id = s.value("model_id", "");
  return id.empty() ? (model.empty() ? "unknown model" : model) : id;
}

std::string Table::markdown() const {
  std::ostringstream o;
  o << "### " << title << "\n\n|";
  for (const auto& h : header) o << " " << h << " |";
  o << "\n|";
  for (std::size_t i = 0; i < header.size(); ++i) o << (i == 0 ? "---" : "---:") << "|";
  o << "\n";
  for (const auto& r : rows) {
    o << "|";
    for (const auto& c : r) o << " " << c << " |";
    o << "\n";
  }
  if (!note.empty()) o << "\n" << note << "\n";
  return o.str();
}

std::string Table::csv() const {
  std::ostringstream o;
  for (std::size_t i = 0; i < header.size(); ++i) o << (i ? "," : "") << csv_cell(header[i]);
  o << "\n";
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) o << (i ? "," : "") << csv_cell(r[i]);
    o << "\n";
  }
  return o.str();
}

std::string Plot::data() const {
  std::ostringstream o;
  o << "x";
  for (const auto& [name, _] : series) o << "\t\"" << name << "\"";
  o << "\n";
  for (std::size_t i = 0; i < x.size(); ++i) {
    o << x[i];
    for (const auto& [_, v] : series) o << "\t" << (i < v.size() && std::isfinite(v[i]) ? fmt(v[i], 4) : "NaN");
    o << "\n";
  }
  return o.str();
}

std::string Plot::gnuplot(const std::string& data_file, const std::string& svg_file) const {
  std::ostringstream o;
  o << "set terminal svg size 720,440 dynamic enhanced font 'sans,12' background '#ffffff'\n"
    << "set output '" << svg_file << "'\n"
    << "set title \"" << title << "\" noenhanced\n"
    << "set xlabel \"" << xlabel << "\"\nset ylabel \"" << ylabel << "\"\n"
    << "set yrange [" << ymin << ":" << ymax << "]\nset grid ytics\nset key outside right top noenhanced\n"
    << "set datafile missing 'NaN'\nset datafile separator '\\t'\n";
  o << "plot ";
  for (std::size_t i = 0; i < series.size(); ++i) {
    const bool paper = series[i].first.find("paper") != std::string::npos;
    o << (i ? ", \\\n     " : "") << "'" << data_file << "' using 0:" << i + 2 << ":xtic(1) with linespoints title columnheader(" << i + 2
      << ") lw 2 pt 7" << (paper ? " dt 2" : "");
  }
  o << "\n";
  return o.str();
}

std::string Report::markdown() const {
  std::ostringstream o;
  o << "# " << title << "\n\nModel: **" << model_label << "**";
  if (model_label.find("not a VLM") != std::string::npos)
    o << ". These figures test the framework; they say nothing about a vision-language model.";
  o << "\n\n";
  for (const auto& t : tables) o << t.markdown() << "\n";
  for (const auto& p : plots) o << "![" << p.title << "](" << p.name << ".svg)\n\n";
  return o.str();
}

Report make_report(const nlohmann::json& meta, const std::vector<Row>& rows, const nlohmann::json& manifest,
                   const nlohmann::json& published, const std::vector<nlohmann::json>& reference_phase_e) {
  Report rep;
  const auto camp = meta.value("campaign", nlohmann::json::object());
  const std::string layout = camp.value("layout", "none");
  rep.title = "Campaign " + camp.value("name", "?") + (camp.value("description", "").empty() ? "" : ": " + camp.value("description", ""));
  std::set<std::string> labels;
  for (const auto& r : rows)
    if (done(r)) labels.insert(model_label(r.summary));
  for (const auto& l : labels) rep.model_label += (rep.model_label.empty() ? "" : ", ") + l;
  if (rep.model_label.empty()) rep.model_label = "no finished episode yet";
  const std::string ours = "ours: " + rep.model_label;
  const std::string paper_model = published.value("model", "paper");

  // the campaign as a whole
  {
    Table t{"summary", "Episodes", {"state", "episodes"}, {}, ""};
    std::map<std::string, std::size_t> by;
    for (const auto& r : rows) ++by[r.state];
    for (const char* s : {"done", "pending", "running", "infra_failed"}) t.rows.push_back({s, std::to_string(by[s])});
    const Cell all = cell(rows, [](const Row&) { return true; });
    t.rows.push_back({"success (of done)", frac(all.pass, all.n) + " (" + pct(all.pass, all.n) + ")"});
    t.note = "Infrastructure failures (a process that crashed, a backend that never answered) are retried and never counted as the model's failures.";
    rep.tables.push_back(t);
  }

  const auto row_p = [](const char* task, const std::string& mode, const std::string& cond) {
    return [=](const Row& r) {
      return arg(r, "task") == task && (mode.empty() || arg(r, "mode") == mode) && (cond.empty() || arg(r, "condition") == cond);
    };
  };

  if (layout == "reasoning") {
    Table t{"table5_reasoning", "Reasoning modes (Table 5): navigation pass per condition, inspection mean score", {}, {}, ""};
    t.header = {"mode", "source", "Rndz C1", "Rndz C2", "Rndz C3", "Rndz sub", "Search C1", "Search C2", "Search C3", "Search sub",
                "Nav pass", "Nav dist (m)", "Insp C1", "Insp C2", "Insp C3", "Insp avg"};
    const auto& pub = published.value("table5_reasoning", nlohmann::json::object()).value("rows", nlohmann::json::object());
    Plot fig{"fig3_pass_rate", "Navigation pass rate by initial condition (Fig. 3)", "initial condition", "pass rate", kConds, {}, 0, 1};
    for (const auto& mode : kModes) {
      std::vector<std::string> r = {mode, ours};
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
      fig.series.emplace_back(mode + " (" + rep.model_label + ")", curve);
      if (pub.contains(mode)) {
        const auto& p = pub[mode];
        std::vector<std::string> q = {mode, "paper: " + paper_model};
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
    rep.tables.push_back(t);
    rep.plots.push_back(fig);
  }

  if (layout == "tools") {
    Table t{"table4_tools", "Tool profiles (Table 4)", {"tool profile", "source", "Rndz dist (m)", "Rndz steps", "Search dist (m)",
                                                         "Search steps", "Nav pass", "Insp score"}, {}, ""};
    const auto& pub = published.value("table4_tools", nlohmann::json::object()).value("rows", nlohmann::json::object());
    std::vector<std::string> profiles;
    for (const auto& r : rows)
      if (std::find(profiles.begin(), profiles.end(), arg(r, "tool_profile")) == profiles.end()) profiles.push_back(arg(r, "tool_profile"));
    for (const auto& prof : profiles) {
      std::vector<std::string> line = {prof, ours};
      std::size_t np = 0, nn = 0;
      for (const char* task : {kRndz, kSearch}) {
        Cell c = cell(rows, [&](const Row& r) { return arg(r, "tool_profile") == prof && arg(r, "task") == task; });
        if (c.n == 0) line.push_back("-"), line.push_back("-");
        else if (c.pass == 0) line.push_back("FAIL"), line.push_back("FAIL");
        else line.push_back(fmt(c.dist(), 3)), line.push_back(fmt(c.steps_sum / c.n, 0));
        np += c.pass, nn += c.n;
      }
      line.push_back(frac(np, nn));
      Cell ic = cell(rows, [&](const Row& r) { return arg(r, "tool_profile") == prof && arg(r, "task") == kInsp; });
      line.push_back(fmt(ic.score(), 1));
      t.rows.push_back(line);
      if (pub.contains(prof)) {
        const auto& p = pub[prof];
        std::vector<std::string> q = {prof, "paper: " + paper_model};
        for (const char* k : {"rendezvous", "search"}) {
          if (p[k].is_null()) q.push_back("FAIL"), q.push_back("FAIL");
          else q.push_back(fmt(p[k]["distance_m"].get<double>(), 3)), q.push_back(std::to_string(p[k]["steps"].get<int>()));
        }
        q.push_back(std::to_string(p["nav_pass"][0].get<int>()) + "/" + std::to_string(p["nav_pass"][1].get<int>()));
        q.push_back(fmt(p["inspection"].get<double>(), 1));
        t.rows.push_back(q);
      }
    }
    rep.tables.push_back(t);
  }

  if (layout == "evolution") {
    Table t{"table6_evolution", "Self-evolution (Table 6): per group and round", {"group", "satellite", "task", "condition"}, {}, ""};
    int max_round = 0;
    for (const auto& r : rows) max_round = std::max(max_round, r.round);
    for (int i = 1; i <= max_round; ++i) t.header.push_back("round " + std::to_string(i));
    t.header.push_back("ours: baseline (round 1)");
    t.header.push_back("ours: best after");
    t.header.push_back("ours: verdict");
    t.header.push_back("paper baseline");
    t.header.push_back("paper best");
    const auto& pub = published.value("table6_evolution", nlohmann::json::object()).value("rows", nlohmann::json::object());
    Plot fig{"fig4_rounds", "Per-round results (Fig. 4): success (navigation) or score/100 (inspection)", "round", "success or score/100", {}, {}, 0, 1};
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
        if (!x || !done(*x)) line.push_back("-"), curve.push_back(NAN);
        else if (x->inspection_score) line.push_back(fmt(*x->inspection_score, 1) + " pt"), curve.push_back(*x->inspection_score / 100);
        else line.push_back(ok(*x) ? "OK " + fmt(x->distance_m.value_or(NAN), 3) + " m, " + std::to_string(x->steps_taken) + " st" : "FAIL " + std::to_string(x->steps_taken) + " st"),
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
                     : best > curve[0] + 1e-9                                   ? "improved"
                     : best < curve[0] - 1e-9                                   ? "worse"
                                                                                : "same");
      line.push_back(pub.contains(g) ? pub[g].value("baseline", "") : "-");
      line.push_back(pub.contains(g) ? pub[g].value("best", "") : "-");
      t.rows.push_back(line);
      fig.series.emplace_back(g, curve);
    }
    rep.tables.push_back(t);
    rep.plots.push_back(fig);
  }

  if (layout == "lab") {
    Table t{"table7_lab", "Lab (Table 7)", {"satellite", "source", "Rndz pass", "Rndz runs", "Rndz rate", "Search pass", "Search runs",
                                            "Search rate", "Insp avg", "Insp runs"}, {}, ""};
    const auto& pub = published.value("table7_lab", nlohmann::json::object()).value("rows", nlohmann::json::object());
    std::vector<std::string> sats;
    for (const auto& r : rows)
      if (std::find(sats.begin(), sats.end(), arg(r, "satellite")) == sats.end()) sats.push_back(arg(r, "satellite"));
    for (const auto& s : sats) {
      std::vector<std::string> line = {s, ours};
      for (const char* kind : {"rendezvous", "search"}) {
        Cell c = cell(rows, [&](const Row& r) { return arg(r, "satellite") == s && arg(r, "task").find(kind) != std::string::npos; });
        line.push_back(std::to_string(c.pass)), line.push_back(std::to_string(c.n)), line.push_back(pct(c.pass, c.n));
      }
      Cell ic = cell(rows, [&](const Row& r) { return arg(r, "satellite") == s && arg(r, "task").find("inspection") != std::string::npos; });
      line.push_back(fmt(ic.score(), 1)), line.push_back(std::to_string(ic.n));
      t.rows.push_back(line);
      if (pub.contains(s)) {
        const auto& p = pub[s];
        t.rows.push_back({s, "paper: " + paper_model, std::to_string(p["rendezvous"][0].get<int>()), std::to_string(p["rendezvous"][1].get<int>()),
                          pct(p["rendezvous"][0].get<int>(), p["rendezvous"][1].get<int>()), std::to_string(p["search"][0].get<int>()),
                          std::to_string(p["search"][1].get<int>()), pct(p["search"][0].get<int>(), p["search"][1].get<int>()),
                          fmt(p["inspection"][0].get<double>(), 1), std::to_string(static_cast<int>(p["inspection"][1].get<double>()))});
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
    rep.tables.push_back(t);
  }

  if (layout == "stress") {
    Table t{"stress", "Stress scenarios (reference phase E)", {"scenario", "task", "mode", "ours: pass/episodes or mean score",
                                                                 "reference (" + std::string("qwen3-vl-235b") + "): pass/runs or mean score"}, {}, ""};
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
      for (const auto& e : reference_phase_e) {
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
                        rn == 0 ? "-" : insp ? fmt(rsn ? rs / rsn : NAN, 1) + " (" + std::to_string(rn) + ")" : frac(rp, rn)});
    }
    t.note = reference_phase_e.empty()
                 ? "The reference's results were not found (set SPACEMIND_SHARED to the folder holding reference/data/config/phase_e_results.jsonl)."
                 : "The reference's rows come from shared/reference/data/config/phase_e_results.jsonl (its world_model mode is our prospective).";
    rep.tables.push_back(t);
  }

  // routing: does each episode get the skills its task declares?
  {
    Table t{"routing", "Skill routing agreement (section 4.3.3)", {"task", "episodes", "task skill as intended", "skill set as intended",
                                                                    "fallback used", "intended"}, {}, ""};
    std::vector<std::string> tasks;
    for (const auto& r : rows)
      if (done(r) && std::find(tasks.begin(), tasks.end(), arg(r, "task")) == tasks.end()) tasks.push_back(arg(r, "task"));
    for (const auto& task : tasks) {
      std::vector<std::string> intended;
      if (manifest.contains("tasks") && manifest["tasks"].contains(task))
        intended = manifest["tasks"][task].value("fallback_skills", std::vector<std::string>{});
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
    rep.tables.push_back(t);
  }

  // overclaims and timings
  {
    Table t{"overclaims", "Overclaims: the agent said it succeeded and geometry said it did not", {"mode", "episodes", "claims of success", "overclaims"}, {}, ""};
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
    rep.tables.push_back(t);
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
    tm.rows.push_back({"episodes per minute (first start to last end)", wall.empty() || last <= first ? "-" : fmt(60.0 * wall.size() / (last - first), 1)});
    tm.note = "Set-up: from starting the episode (cold: launching its deployment; warm: its begin, a relaunch included) to the end "
              "of its first step, less that step's model call.";
    rep.tables.push_back(tm);
  }
  return rep;
}

}  // namespace sm::campaign
