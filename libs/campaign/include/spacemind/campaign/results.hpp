// A campaign's results in SQLite (WAL; safe with several writers on one host: the local jobs; on a
// cluster the runner alone, merging its array tasks' result files):
// one row per episode, from 'pending' to 'running' to 'done' (the model's outcome, success or not)
// or 'infra_failed' (the infrastructure failed more often than the retry limit; never counted as
// the model's failure). Every write is one transaction; a killed writer leaves the file consistent.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/campaign/campaign.hpp"

struct sqlite3;

namespace sm::campaign {

struct Row {
  std::string key, group, state;  // pending | running | done | infra_failed
  int round = 0, repetition = 1, attempts = 0, infra_attempts = 0;
  std::size_t order = 0;
  nlohmann::json args;     // the deployment args
  nlohmann::json summary;  // summary.json (done rows)
  nlohmann::json steps;    // per-step statistics
  nlohmann::json timing;   // wall_s, setup_s, teardown_s
  std::string infra_error, folder;
  int domain = -1;
  double started_at = 0, finished_at = 0;  // unix seconds
  // summary fields, as columns
  std::optional<bool> success;
  std::string failure, task, satellite, mode, condition, tool_profile;
  std::optional<double> distance_m, inspection_score, delta_v_used;
  int steps_taken = 0;
  bool overclaim = false;
  std::string verdict_source = "referee";  // referee (from truth), operator (the lab: no truth), none (no verdict in time)
  std::string protocol;                    // paper | spacemind (libs/protocol); empty: not recorded (an older summary)
};

struct Counts {
  std::size_t total = 0, pending = 0, running = 0, done = 0, infra_failed = 0, successes = 0;
};

class ResultsDb {
 public:
  // Opens (creating) the file; throws std::runtime_error naming the file on failure.
  explicit ResultsDb(const std::string& path);
  ~ResultsDb();
  ResultsDb(const ResultsDb&) = delete;
  ResultsDb& operator=(const ResultsDb&) = delete;

  // Records the campaign and its episodes (new keys as 'pending'). Refuses (returns the reason) a
  // file whose episodes differ from what this database already holds under the same keys.
  std::string register_campaign(const Campaign& c, const nlohmann::json& provenance);
  nlohmann::json meta() const;  // campaign name, file, hash, provenance, layout

  // Takes the next pending episode (in campaign order; rounds of a group only after the previous
  // round is done) and marks it running with its folder and domain; nullopt when none is ready.
  std::optional<Row> claim_next(const std::string& folder_root, int domain);

  void finish(const std::string& key, const nlohmann::json& summary, const nlohmann::json& steps, const nlohmann::json& timing);
  // An infrastructure failure: back to pending while infra_attempts < max_attempts, else infra_failed.
  void infra_failure(const std::string& key, const std::string& why, int max_attempts);
  // Interrupted (Ctrl-C): back to pending, the attempt not counted.
  void release(const std::string& key);

  std::vector<Row> rows() const;
  std::vector<Row> running() const;
  Counts counts() const;
  // The hosts (gethostname) that have opened this file, first first: the runner's only, by design
  // (Slurm array tasks on other nodes hand back result files instead).
  std::vector<std::string> opened_by() const;

 private:
  void exec(const std::string& sql) const;
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace sm::campaign
