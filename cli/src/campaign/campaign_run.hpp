// The campaign runner's parts, shared by its files (private to the spacemind program):
//   campaign_cmd.cpp    `spacemind campaign list|run|status|report|worker`: loading and preparing a run
//   worker.cpp          the worker: claims episodes from the database and runs them, warm or cold
//   local_executor.cpp  --executor local: --jobs workers on this machine
//   slurm_executor.cpp  --executor slurm: the workers as a Slurm job array
//   task_files.cpp      Slurm across nodes: a task's assignment file and its result files, merged by the runner
//   progress.cpp        the progress lines and the closing line, from the database
//   report_cmd.cpp      `status` and `report`
//   common.cpp          what they share: the output folder, provenance, importing a finished episode
#pragma once

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/campaign/campaign.hpp"
#include "spacemind/campaign/results.hpp"
#include "spacemind/cli.hpp"
#include "warm_session.hpp"  // EpisodeOutcome

namespace sm::cli::campaign_run {

namespace fs = std::filesystem;
using campaign::Campaign;
using campaign::ResultsDb;
using campaign::Row;
using nlohmann::json;

// SIGINT/SIGTERM seen: the runner and the worker stop cleanly (the episode in flight is released).
extern std::atomic<bool> g_stop;

double now_s();
std::string hms(double seconds);         // "h:mm:ss", "-" when not finite
json read_json_file(const fs::path& f);  // null when unreadable
// The source tree this home comes from (the build tree links config/ to it); an installed home is its own.
fs::path source_root();
// What produced the numbers: commit, dirty tree, model, endpoint, start time.
json provenance(const Parsed& o);

struct Out {
  fs::path dir, db, episodes;
};
Out out_of(const Campaign& c, const Parsed& o);
// The results of a campaign: a DIR holding results.sqlite, or a campaign NAME|FILE whose default
// --out holds them (--out wins). Says why on stderr when there are none.
std::optional<std::pair<fs::path, std::unique_ptr<ResultsDb>>> open_results(const std::string& what, const Parsed& o);

// What to tell a person about an episode that did not finish: its summary's named failure when it
// has one (run writes one for every episode that started), else the last line its log holds,
// quoted as it is (never interpreted: the exit code says what kind of end it was).
std::string episode_why(const std::string& folder, const std::string& log);
// An episode ended with a summary: the model's outcome (success or not) goes into the database.
// timing: what the runner measured (wall_s from begun_s; set-up to the first step, the first model
// call taken out; teardown after the last step), with the path's own figures added. False and
// *why (no summary.json, or one that does not match the schema) when there is none to import.
bool import_finished(ResultsDb& db, const Row& r, double begun_s, double ended_s, json timing = json::object(), std::string* why = nullptr);
// The options a runner passes on to its workers.
std::vector<std::string> worker_options(const Parsed& o);

// What an episode's end does to its row: finished is imported (an infrastructure failure when it has
// no summary), an infrastructure failure counted (up to attempts), interrupted released. Refused:
// released, and false (the campaign stops: a configuration error). who: the worker, for messages.
bool record_outcome(ResultsDb& db, const Row& row, const EpisodeOutcome& r, const json& timing, int attempts, const std::string& who);
std::string this_host();  // gethostname

// Slurm across nodes (task_files.cpp): no array task opens results.sqlite (SQLite's WAL does not work
// over a network file system). The runner writes each task an assignment (the campaign's facts and
// the episodes it claimed for it: key, group, folder, attempt, args); the task writes one result file
// per episode, results/<key>.a<attempt>.json, atomically; the runner merges them.
struct Assignment {
  json campaign;  // name, deployment, evolution, operator (the database's meta)
  std::vector<Row> episodes;
};
bool write_assignment(const fs::path& file, const json& campaign_meta, const std::vector<Row>& rows, std::string* error);
std::optional<Assignment> read_assignment(const fs::path& file, std::string* error);
fs::path result_file(const fs::path& results_dir, const std::string& key, int attempt);
bool write_result(const fs::path& results_dir, const Row& row, const EpisodeOutcome& r, const json& timing, const std::string& worker,
                  std::string* error);
// Each result whose row is running that attempt goes into the database once (record_outcome), and
// every result file read moves to results/merged/ (one its row no longer waits for too: a runner
// killed between the two steps). Files that are not results are left alone, with a message.
struct MergeCount {
  std::size_t merged = 0, refused = 0;
};
MergeCount merge_results(ResultsDb& db, const fs::path& results_dir, int attempts);

// `spacemind campaign worker DIR` (worker.cpp): from the database, or with --assignment FILE from
// that file, writing result files instead (a Slurm array task on any node).
int cmd_worker(const std::string& dir, const Parsed& o, const std::string& self_exe);

// Progress from the database, whoever runs the episodes (progress.cpp): one line per episode that
// ended since t0 (and per infrastructure failure), with done/total, the running success rate and an ETA.
struct Progress {
  double t0 = now_s();
  std::size_t finished_here = 0, position = 0;  // position: episodes ended, as of the line being printed
  std::set<std::string> ended;                  // counted in position
  std::map<std::string, int> infra;             // infrastructure attempts already reported

  // What had ended before this runner started is counted, not reported.
  explicit Progress(ResultsDb& db);
  void update(ResultsDb& db);
  void line(ResultsDb& db, const Row& r, const std::string& what);
};
// The closing line, and the runner's exit code.
int finish_line(const Campaign& c, ResultsDb& db, const Progress& pr, bool stopped, bool config_error, bool limited);

// The executors (local_executor.cpp, slurm_executor.cpp).
int run_local(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const Parsed& o);
bool slurm_job_alive(const std::string& job);
// The campaign's array still in the queue (slurm/job: its id, or the name it was submitted under),
// as three squeue answers in a row say; "" when there is none.
std::string slurm_find_job(const fs::path& sdir);
int run_slurm(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const Parsed& o);

// `status` and `report` (report_cmd.cpp).
int cmd_status(const std::string& target, const Parsed& o);
int cmd_report(const std::string& target, const Parsed& o);

}  // namespace sm::cli::campaign_run
