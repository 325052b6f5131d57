// `spacemind campaign status` and `report`: what the database holds, and the paper's tables from it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "campaign_run.hpp"
#include "child_process.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/campaign/report.hpp"
#include "spacemind/evolution/store.hpp"
#include "spacemind/paths.hpp"

namespace sm::cli::campaign_run {

int cmd_status(const std::string& target, const Parsed& o) {
  auto opened = open_results(target, o);
  if (!opened) return 1;
  auto& [f, dbp] = *opened;
  ResultsDb& db = *dbp;
  const auto meta = db.meta();
  const auto k = db.counts();
  const auto rows = db.rows();
  std::printf("campaign %s (%s)\n  results %s\n", meta.value("campaign", json::object()).value("name", "?").c_str(),
              meta.value("campaign", json::object()).value("file", "?").c_str(), f.c_str());
  const auto prov = meta.value("provenance", json::object());
  std::printf("  commit %s%s | model %s | endpoint %s\n",
              prov.value("git_commit", json("unknown")).is_string() ? prov["git_commit"].get<std::string>().c_str() : "unknown",
              prov.value("git_dirty", false) ? " (with uncommitted changes)" : "", prov.value("model", "?").c_str(),
              prov.value("endpoint", "?").c_str());
  std::printf("  %zu episodes: %zu done (%zu succeeded, %s), %zu running, %zu pending, %zu infrastructure failures\n", k.total, k.done,
              k.successes, k.done ? (std::to_string(static_cast<int>(std::lround(100.0 * k.successes / k.done))) + "%").c_str() : "-",
              k.running, k.pending, k.infra_failed);
  for (const auto& r : rows)
    if (r.state == "infra_failed" || (r.state == "pending" && r.infra_attempts > 0))
      std::printf("  infrastructure: %s (%d attempt(s)): %s\n", r.key.c_str(), r.infra_attempts, r.infra_error.c_str());
  for (const auto& r : rows)
    if (r.state == "running") std::printf("  running: %s (domain %d)\n", r.key.c_str(), r.domain);
  return 0;
}

// The project's shared data (the reference's results): $SPACEMIND_SHARED, else shared/ beside the
// source tree this home comes from.
namespace {

std::optional<fs::path> shared_dir() {
  std::error_code ec;
  if (const char* e = std::getenv("SPACEMIND_SHARED"); e && *e) return fs::path(e);
  const fs::path beside = source_root().parent_path() / "shared";
  if (fs::is_directory(beside, ec)) return beside;
  return std::nullopt;
}

std::vector<json> reference_phase_e() {
  std::vector<json> out;
  const auto dir = shared_dir();
  if (!dir) return out;
  std::ifstream in(*dir / "reference/data/config/phase_e_results.jsonl");
  for (std::string line; std::getline(in, line);) {
    auto j = json::parse(line, nullptr, false);
    if (j.is_object()) out.push_back(j);
  }
  return out;
}

}  // namespace

int cmd_report(const std::string& target, const Parsed& o) {
  auto opened = open_results(target, o);
  if (!opened) return 1;
  auto& [f, dbp] = *opened;
  ResultsDb& db = *dbp;
  const auto rows = db.rows();
  auto rep = campaign::make_report(db.meta(), rows, read_json_file(paths::config_file("manifest.json")),
                                   read_json_file(paths::home() + "/campaigns/published/paper.json"), reference_phase_e());
  const fs::path dir = f.parent_path() / "report";
  std::error_code ec;
  fs::create_directories(dir, ec);
  // self-evolution: what each group's workspace learned, and its audit trail in numbers
  const fs::path workspaces = f.parent_path() / "workspaces";
  if (db.meta().value("campaign", json::object()).value("evolution", false) && fs::is_directory(workspaces, ec)) {
    campaign::Table t{"learned_skills",
                      "Learned skills per group (workspaces/<group>; `spacemind skills list|diff|audit` shows the rest)",
                      {"group", "skill", "version", "source", "status", "applied in", "succeeded after", "trigger"},
                      {},
                      ""};
    campaign::Table a{"mutation_audit",
                      "Mutation audit per group (every proposal, rejects included)",
                      {"group", "proposals", "applied", "no_change", "rejected", "rejections by reason", "disabled by outcome"},
                      {},
                      ""};
    std::vector<fs::path> groups;
    for (const auto& e : fs::directory_iterator(workspaces, ec))
      if (fs::exists(e.path() / "workspace.json")) groups.push_back(e.path());
    std::sort(groups.begin(), groups.end());
    for (const auto& g : groups) {
      evolution::LearnedStore store(g.string(), evolution::LearnedStore::bound_task(g.string()));
      const auto outcomes = store.outcomes();
      for (const auto& s : store.learned()) {
        int applied = 0, ok = 0;
        for (const auto& o : outcomes)
          for (const auto& x : o.value("applied", json::array()))
            if (x.value("name", "") == s.name) ++applied, ok += o.value("success", false) ? 1 : 0;
        t.rows.push_back({g.filename().string(), s.name, std::to_string(s.version), s.source, s.status,
                          std::to_string(applied) + " episode(s)", std::to_string(ok) + "/" + std::to_string(applied),
                          s.trigger_condition.substr(0, 80)});
      }
      int proposals = 0, applied = 0, none = 0, rejected = 0, disabled = 0;
      std::map<std::string, int> why;
      for (const auto& e : store.audit()) {
        if (!e.contains("verdict")) continue;  // an operator's revert
        if (e.value("origin", "") == "outcome") ++disabled;
        if (e.value("origin", "") != "reflection") continue;  // outcome-driven disables and the operator's commands
        ++proposals;
        const std::string code = e["verdict"].value("code", "");
        if (code == "no_change")
          ++none;
        else if (e["verdict"].value("accepted", false))
          ++applied;
        else
          ++rejected, ++why[code];
      }
      std::string reasons;
      for (const auto& [k, n] : why) reasons += (reasons.empty() ? "" : ", ") + k + " " + std::to_string(n);
      a.rows.push_back({g.filename().string(), std::to_string(proposals), std::to_string(applied), std::to_string(none),
                        std::to_string(rejected), reasons.empty() ? "-" : reasons, std::to_string(disabled)});
    }
    rep.tables.push_back(t);
    rep.tables.push_back(a);
  }
  std::string werr;
  for (const auto& t : rep.tables)
    if (!files::write_atomic((dir / (t.name + ".csv")).string(), t.csv(), &werr))
      std::fprintf(stderr, "campaign report: %s\n", werr.c_str());
  std::string plots_note;
  for (const auto& p : rep.plots) {
    const std::string data = (dir / (p.name + ".dat")).string(), gp = (dir / (p.name + ".gp")).string(),
                      svg = (dir / (p.name + ".svg")).string();
    files::write_atomic(data, p.data(), &werr);
    files::write_atomic(gp, p.gnuplot(data, svg + ".tmp"), &werr);
    const std::string r = capture_stdout({"gnuplot", gp});
    if (fs::exists(svg + ".tmp", ec) && fs::file_size(svg + ".tmp", ec) > 0) {
      fs::rename(svg + ".tmp", svg, ec);
    } else {
      plots_note += "  " + p.name + ": gnuplot did not draw it (is gnuplot installed?); its data is " + data + "\n";
    }
  }
  const std::string md = rep.markdown();
  files::write_atomic((dir / "report.md").string(), md, &werr);
  std::fputs(md.c_str(), stdout);
  std::printf("report: %s (report.md, one CSV per table, SVG plots)\n%s", dir.c_str(), plots_note.c_str());
  return 0;
}

}  // namespace sm::cli::campaign_run
