// What the campaign runner's parts share (campaign_run.hpp).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "campaign_run.hpp"
#include "child_process.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/record/episode_record.hpp"

namespace sm::cli::campaign_run {

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

json read_json_file(const fs::path& f) {
  std::ifstream in(f);
  auto j = json::parse(in, nullptr, false);
  return j.is_discarded() ? json() : j;
}

fs::path source_root() {
  std::error_code ec;
  const fs::path cfg = fs::canonical(paths::home() + "/config", ec);
  return ec ? fs::path(paths::home()) : cfg.parent_path();
}

json provenance(const Parsed& o) {
  const std::string dir = source_root().string();
  std::string commit = capture_stdout({"git", "-C", dir, "rev-parse", "HEAD"});
  const std::string dirty = commit.empty() ? "" : capture_stdout({"git", "-C", dir, "status", "--porcelain", "--untracked-files=no"});
  json p = {{"git_commit", commit.empty() ? json(nullptr) : json(commit)},
            {"git_dirty", !dirty.empty()},
            {"model", o.get("model", "standin")},
            {"model_id", o.get("model-id", "")},
            {"endpoint", o.get("vlm-url", "the stand-in started per episode")},
            {"started_at", now_s()}};
  return p;
}

Out out_of(const Campaign& c, const Parsed& o) {
  Out r;
  r.dir = fs::absolute(o.get("out", "runs/campaigns/" + c.name));
  r.db = r.dir / "results.sqlite";
  r.episodes = r.dir / "episodes";
  return r;
}

std::optional<std::pair<fs::path, std::unique_ptr<ResultsDb>>> open_results(const std::string& what, const Parsed& o) {
  std::error_code ec;
  fs::path f;
  if (o.has("out"))
    f = fs::absolute(o.get("out")) / "results.sqlite";
  else if (fs::exists(fs::path(what) / "results.sqlite", ec))
    f = fs::absolute(what) / "results.sqlite";
  else
    f = fs::absolute("runs/campaigns/" + fs::path(what).stem().string()) / "results.sqlite";
  if (!fs::exists(f, ec)) {
    std::fprintf(stderr, "spacemind campaign: no results for '%s' (looked for %s; give the campaign's folder or --out)\n", what.c_str(),
                 f.c_str());
    return std::nullopt;
  }
  return std::make_pair(f, std::make_unique<ResultsDb>(f.string()));
}

std::atomic<bool> g_stop{false};

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "-";
  char b[32];
  const long t = std::lround(s);
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

std::string episode_why(const std::string& folder, const std::string& log) {
  if (const auto s = record::read_summary(folder).summary; s && !s->failure.empty())
    return s->failure + (s->detail.empty() ? "" : ": " + s->detail);
  std::ifstream in(log);
  std::string last;
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) last = line;
  return last;
}

bool import_finished(ResultsDb& db, const Row& r, double begun_s, double ended_s, json timing, std::string* why) {
  const fs::path dir = r.folder;
  const record::SummaryRead read = record::read_summary(dir);
  const auto& summary = read.summary;
  if (!summary) {
    if (why) *why = read.present ? "the episode's summary.json cannot be read: " + read.error : "the episode ended without a summary.json";
    return false;
  }
  const record::StepStats st = record::step_stats(dir);
  if (begun_s > 0) {
    timing["wall_s"] = ended_s - begun_s;
    if (st.first_stamp_s) timing["setup_s"] = *st.first_stamp_s - begun_s - st.first_model_s.value_or(0.0);
    if (st.last_stamp_s) timing["teardown_s"] = ended_s - *st.last_stamp_s;
  }
  db.finish(r.key, record::to_json(*summary), st.stats, timing);
  return true;
}

std::vector<std::string> worker_options(const Parsed& o) {
  std::vector<std::string> a;
  for (const char* k : {"model", "vlm-url", "model-id", "timeout", "retries"})
    if (o.has(k)) a.push_back(std::string("--") + k), a.push_back(o.get(k));
  if (o.has("cold")) a.push_back("--cold");
  return a;
}

}  // namespace sm::cli::campaign_run
