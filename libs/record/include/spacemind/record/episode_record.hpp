// The episode record: what an episode folder holds, and the one writer and the one reader of each
// file in it. Everything that writes or reads an episode folder goes through here: the referee and
// `spacemind run` (summary.json), memory (steps.jsonl), the model client (trace.jsonl), the agent
// (frames/), the simulator (sim-truth.jsonl), and the campaign, its report and the ground (readers).
//
//   DIR/summary.json        the outcome (schema below, versioned)
//   DIR/steps.jsonl         one line per step (memory's StepRecord, as JSON)
//   DIR/trace/trace.jsonl   every model call (request, raw reply, timing); images in trace/images/
//   DIR/sim-truth.jsonl     the embedded simulator's executed and refused commands, with poses
//   DIR/frames/             the camera frames the agent was given, one file per step
//   DIR/launch.log          the launcher's log (for people; no program parses it)
//   DIR/launch-status.json  the launcher's machine-readable status (cli/src/launch/launch_status.hpp)
//
// Writes are whole or nothing: summary.json is written temp + fsync + rename; a .jsonl line is
// appended whole or cut back (sm::files::append_whole). Readers skip nothing silently: a line that
// does not parse is counted, and a summary that does not match the schema is an error naming the field.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::record {

// The episode folder's files, by name.
inline constexpr std::string_view kSummaryFile = "summary.json";
inline constexpr std::string_view kStepsFile = "steps.jsonl";
inline constexpr std::string_view kTraceDir = "trace";
inline constexpr std::string_view kTraceFile = "trace.jsonl";  // inside kTraceDir
inline constexpr std::string_view kSimTruthFile = "sim-truth.jsonl";
inline constexpr std::string_view kFramesDir = "frames";
inline constexpr std::string_view kLaunchLog = "launch.log";
inline constexpr std::string_view kLaunchStatus = "launch-status.json";

// The paths of one episode folder.
struct EpisodeFolder {
  std::filesystem::path dir;
  std::filesystem::path summary() const { return dir / kSummaryFile; }
  std::filesystem::path steps() const { return dir / kStepsFile; }
  std::filesystem::path trace_dir() const { return dir / kTraceDir; }
  std::filesystem::path trace() const { return dir / kTraceDir / kTraceFile; }
  std::filesystem::path sim_truth() const { return dir / kSimTruthFile; }
  std::filesystem::path frames() const { return dir / kFramesDir; }
  std::filesystem::path frame(const std::string& name) const { return dir / kFramesDir / name; }
  std::filesystem::path launch_log() const { return dir / kLaunchLog; }
  std::filesystem::path launch_status() const { return dir / kLaunchStatus; }
};

// ------------------------------------------------------------------------------------ summary.json
// Version 1. Every summary has the fields below; `fields` holds the rest (the referee's measures:
// final_surface_distance_m, delta_v_used, delta_v_unit, inspection_score, collisions, route, model,
// prompt_hash, referee_verdict, ...), kept as they came. `verdict_source` says who judged:
// "referee" (from truth), "operator" (the lab: the operator's verdict, no truth), "none" (no
// operator verdict in time), "referee-from-bus" (spacemind run wrote the referee's verdict because
// the referee could not) or "launcher" (no verdict: the deployment ended the episode; `failure`
// names why). `failure` is null in the file when empty.
inline constexpr int kSummaryVersion = 1;

namespace verdict_source {
inline constexpr std::string_view kReferee = "referee";
inline constexpr std::string_view kOperator = "operator";
inline constexpr std::string_view kNone = "none";
inline constexpr std::string_view kRefereeFromBus = "referee-from-bus";
inline constexpr std::string_view kLauncher = "launcher";
}  // namespace verdict_source

struct Summary {
  std::string episode_id, task, satellite, mode, condition;
  bool success = false;
  std::string failure;  // empty on success
  std::string detail;
  unsigned steps = 0;
  std::string verdict_source;
  nlohmann::json fields = nlohmann::json::object();
};

// The file's JSON: schema_version, the fields above, then `fields` (which cannot override them).
nlohmann::json to_json(const Summary& s);
// From a parsed summary: nullopt and *error naming the field when a required one is missing or of
// the wrong type, or when schema_version is newer than this build reads. A summary without
// schema_version (written before version 1) is read as version 1.
std::optional<Summary> summary_from_json(const nlohmann::json& j, std::string* error);

// temp + fsync + rename, the folder created when missing. False and *error on failure (the old
// file, if any, is then untouched).
bool write_summary(const std::filesystem::path& dir, const Summary& s, std::string* error);

struct SummaryRead {
  bool present = false;            // the file exists
  std::optional<Summary> summary;  // it parsed and matched the schema
  std::string error;               // why not, when present but not read
};
SummaryRead read_summary(const std::filesystem::path& dir);

// ------------------------------------------------------------------------------------- steps.jsonl
// One step's record appended whole (fsync with sync). False and *error on failure.
bool append_step(const std::filesystem::path& dir, const nlohmann::json& step, bool sync, std::string* error);

struct StepsRead {
  std::vector<nlohmann::json> steps;  // in file order
  std::size_t unreadable = 0;         // lines that were not a JSON object
};
StepsRead read_steps(const std::filesystem::path& dir);
std::size_t count_steps(const std::filesystem::path& dir);

// What a campaign keeps of an episode's steps: counts by tool, refusals, model latency, prompt
// size; and the first and last step's stamps (for set-up and teardown times).
struct StepStats {
  nlohmann::json stats = nlohmann::json::object();
  std::optional<double> first_stamp_s, first_model_s, last_stamp_s;
};
StepStats step_stats(const std::filesystem::path& dir);

// --------------------------------------------------------------------- the other files, line-wise
// One line appended to a .jsonl file of the folder (trace, sim-truth, steps), whole or not at all;
// the JSON with invalid UTF-8 replaced. fsync with sync.
bool append_line(const std::filesystem::path& file, const nlohmann::json& line, bool sync, std::string* error);
// A .jsonl file of the folder (trace, sim-truth): its objects in order, unreadable lines counted.
StepsRead read_jsonl(const std::filesystem::path& file);
// The frame file of a step: step_NNN.png, or .jpg for any other image type.
std::string frame_name(unsigned step, std::string_view mime);
// One camera frame, temp + fsync + rename.
bool write_frame(const std::filesystem::path& dir, const std::string& name, std::string_view bytes, std::string* error);

}  // namespace sm::record
