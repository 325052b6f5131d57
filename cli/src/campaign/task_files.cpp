#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "campaign_run.hpp"
#include "spacemind/atomic_file.hpp"

namespace sm::cli::campaign_run {

// Slurm across nodes without the database off the runner's host: SQLite's WAL needs shared memory
// that a network file system does not give, so an array task never opens results.sqlite. The runner
// hands each task an assignment file (the campaign's facts and the episodes it claimed for it); the
// task writes one result file per episode (temp + fsync + rename: whole or absent); the runner merges
// each into the database once (a row takes a result only while it is running the same attempt) and
// moves the file to results/merged/.

namespace {

const char* kind_name(EpisodeOutcome::Kind k) {
  switch (k) {
    case EpisodeOutcome::Kind::Finished: return "finished";
    case EpisodeOutcome::Kind::Refused: return "refused";
    case EpisodeOutcome::Kind::InfraFailure: return "infra_failure";
    case EpisodeOutcome::Kind::Interrupted: return "interrupted";
  }
  return "infra_failure";
}

std::optional<EpisodeOutcome::Kind> kind_of(const std::string& s) {
  for (auto k : {EpisodeOutcome::Kind::Finished, EpisodeOutcome::Kind::Refused, EpisodeOutcome::Kind::InfraFailure,
                 EpisodeOutcome::Kind::Interrupted})
    if (s == kind_name(k)) return k;
  return std::nullopt;
}

}  // namespace

std::string this_host() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) return "host";
  return host;
}

bool record_outcome(ResultsDb& db, const Row& row, const EpisodeOutcome& r, const json& timing, int attempts, const std::string& who) {
  switch (r.kind) {
    case EpisodeOutcome::Kind::Finished:
      if (std::string why; !import_finished(db, row, r.begun_s, r.ended_s, timing, &why)) db.infra_failure(row.key, why, attempts);
      return true;
    case EpisodeOutcome::Kind::Refused:
      db.release(row.key);
      std::fprintf(stderr, "worker %s: %s was refused: %s\n", who.c_str(), row.key.c_str(), r.why.c_str());
      return false;
    case EpisodeOutcome::Kind::InfraFailure:
      db.infra_failure(row.key, r.why, attempts);
      std::fprintf(stderr, "worker %s: %s: infrastructure failure: %s\n", who.c_str(), row.key.c_str(), r.why.c_str());
      return true;
    case EpisodeOutcome::Kind::Interrupted: db.release(row.key); return true;
  }
  return true;
}

bool write_assignment(const fs::path& file, const json& campaign_meta, const std::vector<Row>& rows, std::string* error) {
  json eps = json::array();
  for (const Row& r : rows)
    eps.push_back({{"key", r.key}, {"group", r.group}, {"folder", r.folder}, {"attempt", r.attempts}, {"args", r.args}});
  const json a = {{"schema", 1}, {"campaign", campaign_meta}, {"episodes", eps}};
  return files::write_atomic(file.string(), a.dump(1) + "\n", error);
}

std::optional<Assignment> read_assignment(const fs::path& file, std::string* error) {
  const json a = read_json_file(file);
  auto fail = [&](const std::string& why) {
    if (error) *error = file.string() + ": " + why;
    return std::nullopt;
  };
  if (!a.is_object()) return fail("not a JSON object (an assignment file is written by the campaign runner)");
  if (a.value("schema", 0) != 1) return fail("schema " + a.value("schema", json()).dump() + " is not 1");
  if (!a.contains("episodes") || !a["episodes"].is_array()) return fail("no episodes array");
  Assignment out;
  out.campaign = a.value("campaign", json::object());
  for (const json& e : a["episodes"]) {
    if (!e.is_object() || !e.contains("key") || !e["key"].is_string() || !e.contains("folder") || !e["folder"].is_string() ||
        !e.contains("args") || !e["args"].is_object())
      return fail("an episode without key, folder and args: " + e.dump());
    for (const auto& [k, v] : e["args"].items())
      if (!v.is_string()) return fail("episode " + e["key"].get<std::string>() + ": arg " + k + " is not a string");
    Row r;
    r.key = e["key"];
    r.group = e.value("group", std::string());
    r.folder = e["folder"];
    r.attempts = e.value("attempt", 1);
    r.args = e["args"];
    out.episodes.push_back(std::move(r));
  }
  return out;
}

fs::path result_file(const fs::path& results_dir, const std::string& key, int attempt) {
  return results_dir / (key + ".a" + std::to_string(attempt) + ".json");
}

bool write_result(const fs::path& results_dir, const Row& row, const EpisodeOutcome& r, const json& timing, const std::string& worker,
                  std::string* error) {
  const json j = {{"key", row.key}, {"attempt", row.attempts}, {"worker", worker},     {"host", this_host()}, {"kind", kind_name(r.kind)},
                  {"why", r.why},   {"begun_s", r.begun_s},    {"ended_s", r.ended_s}, {"timing", timing}};
  return files::write_atomic(result_file(results_dir, row.key, row.attempts).string(), j.dump() + "\n", error);
}

MergeCount merge_results(ResultsDb& db, const fs::path& results_dir, int attempts) {
  MergeCount n;
  std::error_code ec;
  if (!fs::is_directory(results_dir, ec)) return n;
  std::map<std::string, Row> running;
  for (Row& r : db.running()) running.emplace(r.key, std::move(r));
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(results_dir, ec))
    if (e.is_regular_file(ec) && e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  const fs::path merged = results_dir / "merged";
  fs::create_directories(merged, ec);
  for (const fs::path& f : files) {
    const json j = read_json_file(f);
    const auto kind = j.is_object() ? kind_of(j.value("kind", std::string())) : std::nullopt;
    auto it = kind ? running.find(j.value("key", std::string())) : running.end();
    if (it != running.end() && it->second.attempts == j.value("attempt", -1)) {
      EpisodeOutcome r;
      r.kind = *kind;
      r.why = j.value("why", std::string());
      r.begun_s = j.value("begun_s", 0.0);
      r.ended_s = j.value("ended_s", 0.0);
      json timing = j.value("timing", json::object());
      timing["host"] = j.value("host", std::string());
      if (!record_outcome(db, it->second, r, timing, attempts, j.value("worker", std::string("?")))) ++n.refused;
      ++n.merged;
      running.erase(it);
    } else if (!kind) {
      std::fprintf(stderr, "campaign: %s is not a task's result (left where it is)\n", f.c_str());
      continue;
    }
    // merged now, or a result its row no longer waits for (merged before a crash of the runner)
    fs::rename(f, merged / f.filename(), ec);
  }
  return n;
}

}  // namespace sm::cli::campaign_run
