// `spacemind skills list|show|diff|revert|disable WORKSPACE ...`: a learned-skill workspace
// (libs/evolution/store.hpp) for the operator: what was learned, each version, what changed, and
// the audit trail; revert and disable are audited with origin "operator".
#include "skills_cmd.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "spacemind/evolution/store.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/safe_name.hpp"

namespace sm::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// A line diff (longest common subsequence; skills are short).
void print_diff(const std::string& a, const std::string& b) {
  const auto x = lines(a), y = lines(b);
  std::vector<std::vector<int>> l(x.size() + 1, std::vector<int>(y.size() + 1, 0));
  for (std::size_t i = x.size(); i-- > 0;)
    for (std::size_t j = y.size(); j-- > 0;) l[i][j] = x[i] == y[j] ? l[i + 1][j + 1] + 1 : std::max(l[i + 1][j], l[i][j + 1]);
  std::size_t i = 0, j = 0;
  while (i < x.size() || j < y.size()) {
    if (i < x.size() && j < y.size() && x[i] == y[j])
      std::printf("  %s\n", x[i].c_str()), ++i, ++j;
    else if (j < y.size() && (i == x.size() || l[i][j + 1] >= l[i + 1][j]))
      std::printf("+ %s\n", y[j++].c_str());
    else
      std::printf("- %s\n", x[i++].c_str());
  }
}

}  // namespace

int cmd_skills(const std::vector<std::string>& pos, const Parsed& o) {
  const std::string action = pos.empty() ? "" : pos[0];
  if (pos.size() < 2) return usage_error("skills", "give an action and a WORKSPACE");
  const fs::path ws = pos[1];
  if (!fs::exists(ws / "workspace.json")) {
    std::fprintf(stderr, "spacemind skills: %s is not a learned-skill workspace (no workspace.json)\n", ws.c_str());
    return 1;
  }
  std::ifstream meta_in(ws / "workspace.json");
  const json meta = json::parse(meta_in, nullptr, false);
  evolution::LearnedStore store(ws.string(), meta.is_object() ? meta.value("task", "") : "");
  const std::string name = pos.size() > 2 ? pos[2] : "";
  std::string err;
  if (action == "list") {
    std::printf("workspace %s (task %s, base %s)\n", ws.c_str(), store.task().empty() ? "(shared)" : store.task().c_str(),
                store.base_snapshot_id().c_str());
    for (const auto& group : {store.learned(), store.rewrites()})
      for (const auto& s : group)
        std::printf("  %-32s v%-3d %-8s %-8s %s / %s  trigger: %s\n", s.name.c_str(), s.version, s.source.c_str(), s.status.c_str(),
                    s.task_scope.empty() ? "-" : s.task_scope[0].c_str(), s.run_mode_scope.empty() ? "-" : s.run_mode_scope[0].c_str(),
                    s.trigger_condition.substr(0, 60).c_str());
    std::size_t torn = 0;
    const auto audit = store.audit(&torn);
    std::size_t accepted = 0;
    for (const auto& a : audit) accepted += a.contains("verdict") && a["verdict"].value("accepted", false);
    std::printf("  audit: %zu entries (%zu accepted)%s; outcomes: %zu episodes\n", audit.size(), accepted,
                torn ? (", " + std::to_string(torn) + " torn line(s) skipped").c_str() : "", store.outcomes().size());
    return 0;
  }
  if (action == "audit") {
    for (const auto& a : store.audit()) std::printf("%s\n", a.dump().c_str());
    return 0;
  }
  if (name.empty()) return usage_error("skills", action + " needs the skill's NAME");
  if (const std::string why = paths::name_problem("skill name", name); !why.empty()) {
    std::fprintf(stderr, "spacemind skills: %s\n", why.c_str());
    return sm::exit_code::kUsage;
  }
  const auto versions = store.versions(name);
  if (versions.empty()) {
    std::fprintf(stderr, "spacemind skills: no learned skill '%s' in %s\n", name.c_str(), ws.c_str());
    return 1;
  }
  if (action == "show") {
    const int v = o.has("version") ? static_cast<int>(o.integer("version")) : versions.back();
    auto text = store.version_text(name, v);
    if (!text) {
      std::fprintf(stderr, "spacemind skills: '%s' has no version %d\n", name.c_str(), v);
      return 1;
    }
    std::fputs(text->c_str(), stdout);
    return 0;
  }
  if (action == "diff") {
    const int to = o.has("to") ? static_cast<int>(o.integer("to")) : versions.back();
    const int from = o.has("from") ? static_cast<int>(o.integer("from")) : (versions.size() > 1 ? versions[versions.size() - 2] : to);
    auto a = store.version_text(name, from), b = store.version_text(name, to);
    if (!a || !b) {
      std::fprintf(stderr, "spacemind skills: '%s' has no version %d\n", name.c_str(), !a ? from : to);
      return 1;
    }
    std::printf("--- %s v%d\n+++ %s v%d\n", name.c_str(), from, name.c_str(), to);
    print_diff(*a, *b);
    return 0;
  }
  if (action == "revert") {
    if (!o.has("version")) return usage_error("skills", "revert needs --version N");
    if (!store.revert(name, static_cast<int>(o.integer("version")), &err)) {
      std::fprintf(stderr, "spacemind skills: %s\n", err.c_str());
      return 1;
    }
    std::printf("%s: version %s restored as version %d\n", name.c_str(), o.get("version").c_str(), store.versions(name).back());
    return 0;
  }
  if (action == "disable") {
    if (!store.disable(name, "operator: " + o.get("reason", "disabled by hand"), &err)) {
      std::fprintf(stderr, "spacemind skills: %s\n", err.c_str());
      return 1;
    }
    std::printf("%s: disabled (version %d)\n", name.c_str(), store.versions(name).back());
    return 0;
  }
  return usage_error("skills", "no action '" + action + "'");
}

}  // namespace sm::cli
