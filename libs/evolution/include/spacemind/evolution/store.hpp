// The learned-skill store: a workspace on disk that you can audit (reference-spec §8.1, §8.6,
// §8.7, and what we do better).
//
//   <ws>/workspace.json                      {task (the binding; "" = shared by a campaign group), created_at, base_snapshot_id}
//   <ws>/learned_skills/<name>/SKILL.md      the current version, in the spec's learned-skill format
//   <ws>/active_skills/<name>/SKILL.md       a rewritten base skill (its front matter kept, so it stays routable)
//   <ws>/history/<name>/v<N>.md              every version ever written (revert restores any)
//   <ws>/audit.jsonl                         append-only: every proposal with its full content and the verdict
//   <ws>/outcomes.jsonl                      append-only: each episode's outcome and the learned skills it had
//
// Every file is written whole (temp + fsync + rename), history first, so a writer killed at any
// point leaves the previous version in place and loadable; audit lines are appended with one
// write() and fsync'd, and a torn last line is skipped (and counted) when read.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/evolution/gate.hpp"
#include "spacemind/skills/skill.hpp"

namespace sm::evolution {

struct AppliedSkill {
  std::string name;
  int version = 0;
  double score = 0;
};

class LearnedStore {
 public:
  // Opens (creating) a workspace bound to task ("" for one shared across tasks); a workspace bound
  // to another task is refused (std::runtime_error, naming both).
  LearnedStore(std::string dir, const std::string& task);

  const std::string& dir() const { return dir_; }
  const std::string& task() const { return task_; }
  std::string base_snapshot_id() const { return base_snapshot_; }

  // The learned skills (current versions; disabled ones included, with status "disabled") and
  // the rewritten base skills.
  std::vector<skills::Skill> learned() const;
  std::vector<skills::Skill> rewrites() const;
  // Skill roots an episode loads: the rewrites first (they replace the base skill of that name).
  std::vector<std::string> roots() const;

  // Applies what the gate accepted (a no_change or a rejection writes no skill) and appends the
  // proposal, whole, with the verdict to the audit log. base: the skill a rewrite starts from.
  // Returns the audit entry; a rendered file that would not load is refused and audited as such.
  // origin: who proposed it (reflection, outcome, operator), as the audit log records it.
  nlohmann::json apply(const Mutation& proposed, const GateVerdict& verdict, const std::string& episode_id,
                       const skills::Skill* rewrite_base = nullptr, const std::string& origin = "reflection");

  // The episode's outcome and the learned skills it had (outcome tracking; the spec's
  // applied_next_episode / success_after_apply, kept as a log rather than edits).
  void record_outcome(const std::string& episode_id, const std::string& task, const std::string& mode, bool success,
                      const std::string& failure, const std::vector<AppliedSkill>& applied);
  // The retrieval query of the next episode of task and mode: the failure modes of its last 5.
  std::string recent_failures(const std::string& task, const std::string& mode, std::size_t last = 5) const;
  // The task a workspace is bound to ("" when shared or when there is no workspace yet).
  static std::string bound_task(const std::string& dir);

  // The top k learned skills for an episode: active, source learned or overlay, scopes matching
  // task and mode (case-insensitive, exact), ranked as the spec does (4 + trigger score +
  // min(0.1 x version, 1); trigger score 0.5 when the trigger has no tokens, else
  // min(1.5 x shared tokens, 6)), then by name.
  // (The prompt shows them in skills::compact_learned's form.)
  std::vector<AppliedSkill> retrieve(const std::string& task, const std::string& mode, const std::string& query, std::size_t k = 3) const;

  // Disables every active learned skill of this task and mode whose episodes over the last
  // `window` outcomes did worse than those without it (at least min_each of each kind); the audit
  // log says why. Returns each skill disabled, with why.
  std::vector<std::pair<std::string, std::string>> auto_disable(const std::string& task, const std::string& mode, std::size_t window = 10,
                                                                std::size_t min_each = 2);

  // Operator commands (each audited, origin "operator"). False and *error on a bad name/version.
  bool disable(const std::string& name, const std::string& why, std::string* error, const std::string& origin = "operator");
  bool revert(const std::string& name, int version, std::string* error);
  std::vector<int> versions(const std::string& name) const;
  std::optional<std::string> version_text(const std::string& name, int version) const;

  std::vector<nlohmann::json> audit(std::size_t* torn_lines = nullptr) const;
  std::vector<nlohmann::json> outcomes() const;

 private:
  std::string write_version(const std::string& name, bool rewrite, const std::string& text, int version, std::string* error);
  void append(const std::string& file, const nlohmann::json& line) const;
  int current_version(const std::string& name, bool* rewrite) const;
  std::string dir_, task_, base_snapshot_;
};

// The learned-skill file (spec §8.6): front matter name, description, source, task_scope,
// run_mode_scope, trigger_condition, decision_type, parent_skill, version, origin_episode_id,
// base_snapshot_id, status; body # Intent, # Trigger, # Rule, # Constraints, # Evidence.
std::string render_learned(const Mutation& m, int version, const std::string& origin_episode, const std::string& base_snapshot,
                           const std::string& status = "active");

}  // namespace sm::evolution
