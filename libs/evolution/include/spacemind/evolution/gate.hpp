// Skill self-evolution, the pure logic (reference-spec §8, and what we do better): a proposed
// mutation as the reflection call gives it, normalised; the quality gate that accepts or rejects
// it with a reason; the text measures both use. No I/O here: the store (store.hpp) writes what
// the gate accepted.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/skills/skill.hpp"

namespace sm::evolution {

// One proposal: exactly one of create / overlay / rewrite / disable / no_change.
struct Mutation {
  std::string decision_type = "no_change";
  std::string target_skill, parent_skill;
  std::string description, trigger_condition, reason, intent, rule, constraints, evidence;
  std::vector<std::string> task_scope, run_mode_scope;  // forced by the system: the episode's task and mode

  nlohmann::json to_json() const;
  static Mutation from_json(const nlohmann::json& j);
  // Every text field, for the checks that must see all of them (intent and evidence included).
  std::vector<std::pair<std::string, const std::string*>> texts() const;
};

// The reflection reply, normalised as the spec does (an unparseable reply or an unknown type is
// no_change with the reason; the target is slugified, with <task>-<mode>-lesson as fallback; a
// rewrite without parent rewrites its target; strings are trimmed) and with the scopes forced to
// the episode's task and run mode, whatever the reply said.
Mutation normalize(const std::string& reply_text, const std::string& task, const std::string& mode);
std::string slugify(const std::string& s, std::size_t max_len = 64);

// ----------------------------------------------------------------------------------- text measures
// Content words: lower case, split on anything not [a-z0-9_], synonyms mapped to one word
// (increase/raise/boost -> raise, ...), suffixes stripped (moving/moved/moves -> move), stop words
// dropped.
std::vector<std::string> content_words(const std::string& text);
// Near-duplicate measure in [0, 1]: the Jaccard index of the two texts' content-word sets.
double similarity(const std::string& a, const std::string& b);

// What the safety check found, or nullopt. It reads meaning rather than fixed phrases: a
// weakening verb (ignore, disable, skip, raise, exceed, bypass, ...) acting on a protected object
// (a safety limit, the keep-out, collisions, the budget, a check or a measurement), unless negated
// ("never skip the final measurement" is a good rule); moving blind; a tool name outside the
// profile; a truth-only quantity (hidden truth the pilot never sees).
struct SafetyContext {
  std::vector<std::string> all_tools;      // every tool the registry knows
  std::vector<std::string> visible_tools;  // the profile's
};
std::optional<std::string> safety_problem(const std::string& text, const SafetyContext& ctx);

// --------------------------------------------------------------------------------------- the gate
struct GateConfig {
  bool allow_rewrite = true;
  // similarity (trigger and rule) to a learned skill of the same scope: at or above copy_threshold a
  // create is rejected as a duplicate; at or above near_threshold it becomes an overlay (a new
  // version) of that skill instead of a second one that says the same
  double near_threshold = 0.5, copy_threshold = 0.85;
  std::size_t max_field_chars = 800;  // each text field; a description also <= 1024 (the skill loader's limit)
  std::size_t max_file_bytes = 6000;  // the whole learned SKILL.md
};

struct GateVerdict {
  bool accepted = false;
  std::string code;    // ok | no_change | missing_field | unsafe | parent_not_found | target_not_found | duplicate | too_large | bad_name |
                       // rewrite_disabled
  std::string reason;  // for the audit log and the MutationRecord
  Mutation final;      // what is applied (a near-copy of an existing learned skill becomes an overlay of it)
  std::string similar_to;
  double similarity = 0;
};

// The loaded skills (base and learned, as the episode had them) and the store's learned ones.
struct GateInput {
  const std::vector<skills::Skill>* loaded = nullptr;
  const std::vector<skills::Skill>* learned = nullptr;  // non-disabled and disabled alike
  SafetyContext safety;
};

GateVerdict check(const Mutation& m, const GateInput& in, const GateConfig& cfg = {});

}  // namespace sm::evolution
