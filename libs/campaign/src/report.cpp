#include "spacemind/campaign/report.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <map>

#include "report_parts.hpp"

namespace sm::campaign {

using report_parts::fmt;

namespace {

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

// "Protocol: **paper** (conditions: paper) | inspection scorer: keyword rubric", from the finished
// episodes' summaries; each distinct value is named, so a campaign that mixed them says so.
std::string protocol_label(const std::vector<Row>& rows) {
  std::set<std::string> protocols, sets, scorers, applied;
  for (const auto& r : rows) {
    if (r.state != "done") continue;
    protocols.insert(r.summary.value("protocol", std::string("spacemind (not recorded)")));
    for (const auto& x : r.summary.value("protocol_rows", nlohmann::json::array()))
      if (x.is_string()) applied.insert(x.get<std::string>());
    sets.insert(r.summary.value("condition_set", std::string("reference-code (not recorded)")));
    if (r.summary.contains("scorer")) scorers.insert(r.summary.value("scorer", std::string()));
  }
  if (protocols.empty()) return "";
  auto join = [](const std::set<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  std::string out = "Protocol: **" + join(protocols) + "** (initial conditions: " + join(sets) + ")";
  if (protocols.count("paper")) out += "; the paper's rows applied: " + (applied.empty() ? std::string("none") : join(applied));
  if (!scorers.empty()) out += " | inspection scorer: " + join(scorers);
  return out + " (README: the differences between the protocols)";
}

std::string Report::markdown() const {
  std::ostringstream o;
  o << "# " << title << "\n\nModel: **" << model_label << "**";
  if (model_label.find("not a VLM") != std::string::npos)
    o << ". These figures test the framework; they say nothing about a vision-language model.";
  o << "\n\n";
  if (!protocol_label.empty()) o << protocol_label << "\n\n";
  for (const auto& t : tables) o << t.markdown() << "\n";
  for (const auto& p : plots) o << "![" << p.title << "](" << p.name << ".svg)\n\n";
  return o.str();
}

Report make_report(const nlohmann::json& meta, const std::vector<Row>& rows, const nlohmann::json& manifest,
                   const nlohmann::json& published, const std::vector<nlohmann::json>& reference_phase_e) {
  using namespace report_parts;
  Report rep;
  const auto camp = meta.value("campaign", nlohmann::json::object());
  const std::string layout = camp.value("layout", "none");
  rep.title = "Campaign " + camp.value("name", "?") + (camp.value("description", "").empty() ? "" : ": " + camp.value("description", ""));
  std::set<std::string> labels;
  for (const auto& r : rows)
    if (done(r)) labels.insert(model_label(r.summary));
  for (const auto& l : labels) rep.model_label += (rep.model_label.empty() ? "" : ", ") + l;
  if (rep.model_label.empty()) rep.model_label = "no finished episode yet";
  rep.protocol_label = protocol_label(rows);
  const ReportInputs in{
      rows, manifest, published, reference_phase_e, rep.model_label, "ours: " + rep.model_label, published.value("model", "paper")};
  summary_table(in, rep);
  // the paper's table for the campaign's layout (none: the campaign's own tables only)
  static const std::map<std::string, void (*)(const ReportInputs&, Report&)> kByLayout = {
      {"reasoning", reasoning_table}, {"tools", tools_table}, {"evolution", evolution_table}, {"lab", lab_table}, {"stress", stress_table}};
  if (auto it = kByLayout.find(layout); it != kByLayout.end()) it->second(in, rep);
  routing_table(in, rep);
  aggregates_table(in, rep);
  overclaim_and_timing_tables(in, rep);
  return rep;
}

}  // namespace sm::campaign
