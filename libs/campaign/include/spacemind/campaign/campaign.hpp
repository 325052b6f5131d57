// Campaign files: a declarative matrix of episodes (task x satellite x mode x condition x tool
// profile x stress x ... x repetitions), with fixed args, per-episode overrides, named groups,
// rounds and seeds. Every axis is a deployment <arg>; the file never names a component parameter.
//
//   name: paper-reasoning
//   layout: reasoning              # how `campaign report` lays the tables out
//   args: {tool_profile: hybrid_nav}
//   matrix: {task: [...], satellite: [...], mode: [...], condition: [C1, C2, C3]}
//   repetitions: 1
//   seed: 1
//   overrides: [{match: {task: search-then-approach}, args: {max_steps: 50}}]
//   groups: [{name: nh-rndz-c3, args: {...}, matrix: {...}, rounds: 5}]
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sm::campaign {

struct EpisodeSpec {
  std::string key;     // unique in the campaign, stable across runs, safe as a folder name
  std::string group;   // "main" for the top-level matrix
  int round = 0;       // 1..rounds for a group with rounds (run in order), else 0
  int repetition = 1;  // 1..repetitions
  std::uint64_t seed = 0;
  std::map<std::string, std::string> args;  // deployment args, seed included
  std::size_t order = 0;                    // position in the campaign
};

struct Campaign {
  std::string name, description, file, layout;
  std::string file_hash;  // of the file's bytes (provenance)
  std::string deployment = "episode.xml";
  bool needs_evolution = false;   // runs only with the evolution component
  std::string operator_script;    // a scripted operator beside each episode (lab rehearsals), absolute path; "" for none
  std::vector<std::string> axes;  // the args the campaign varies, in matrix order
  std::vector<EpisodeSpec> episodes;
};

// What values are known, for validation (empty lists: anything goes).
struct Known {
  std::vector<std::string> tasks, satellites, modes, conditions, tool_profiles, stress, args;
  static Known shipped();  // from config/ (manifest, sim, tool profiles); args left empty
  // "" when the value is known for this arg (or nothing is known of it), else what is wrong:
  // "unknown satellite 'Hubble' (known: CAPSTONE, ...)" and, for a near miss, "did you mean"
  std::string problem(const std::string& arg, const std::string& value) const;
};

// Loads and expands a campaign file; nullopt with every problem named (file, key, value) in error.
std::optional<Campaign> load(const std::string& path, const Known& known, std::string* error);
// NAME (a shipped campaign in <home>/campaigns/NAME.yaml) or a path to a file.
std::string resolve(const std::string& name_or_file);
std::vector<std::string> shipped_names();

}  // namespace sm::campaign
