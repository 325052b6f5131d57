#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "campaign_run.hpp"
#include "child_process.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/exit_codes.hpp"

namespace sm::cli::campaign_run {

// --executor slurm: the campaign as Slurm job arrays. The runner (on its own host, the only one that
// opens results.sqlite) claims the ready episodes, writes each array task an assignment file
// (task_files.cpp) and submits the array; each task is one worker (warm, or one episode each with
// --cold) on whichever node Slurm gives it, writing one result file per episode; the runner merges
// them as they come, shows progress, and when the array is gone counts an episode its task left
// without a result as an infrastructure failure and submits what is ready next (retries, a group's
// next round). Ctrl-C cancels the array (its tasks release their episodes). A runner that was killed
// finds its array again on --resume (slurm/job: its id, or the name it was being submitted under).
bool slurm_job_alive(const std::string& job) {
  return !job.empty() && !capture_stdout({"squeue", "--noheader", "--jobs", job, "--format", "%i"}).empty();
}

namespace {
// Gone from the queue, as three answers in a row say (0.5 s apart): one squeue that times out on a
// loaded slurmctld answers nothing, and taking that for the end would count a running array's
// episodes as failed and run them again.
bool slurm_job_gone(const std::string& job) {
  for (int i = 0; i < 3; ++i) {
    if (slurm_job_alive(job)) return false;
    if (i < 2) std::this_thread::sleep_for(std::chrono::milliseconds(500));  // between squeue answers: nothing to wait on
  }
  return true;
}
}  // namespace

// slurm/job holds the array's id, or "submitting NAME" while sbatch runs: a runner killed then finds
// the array by its name.
std::string slurm_find_job(const fs::path& sdir) {
  std::ifstream in(sdir / "job");
  std::string line;
  std::getline(in, line);
  if (line.rfind("submitting ", 0) == 0) {
    const std::string name = line.substr(11);
    line.clear();
    for (int i = 0; i < 3 && line.empty(); ++i) {  // three answers, as for an id
      if (i) std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const std::string id = capture_stdout({"squeue", "--noheader", "--name", name, "--format", "%A"});
      line = id.substr(0, id.find_first_of(" \n"));
    }
  }
  return !line.empty() && !slurm_job_gone(line) ? line : std::string();
}

namespace {

struct Submission {
  std::string job;  // empty: not submitted (the reason was printed)
  std::size_t tasks = 0, batch = 0;
};

Submission submit(const std::string& self_exe, const Campaign& c, const json& meta, const fs::path& sdir, const std::vector<Row>& rows,
                  int number, const Parsed& o) {
  const int jobs = static_cast<int>(o.integer("jobs", 1));
  Submission s;
  s.batch = o.has("batch") ? static_cast<std::size_t>(o.integer("batch")) : o.has("cold") ? 1 : (rows.size() + jobs - 1) / jobs;
  s.tasks = (rows.size() + s.batch - 1) / s.batch;
  const fs::path adir = sdir / ("submission-" + std::to_string(number));
  std::string err;
  for (std::size_t t = 0; t < s.tasks; ++t) {
    const auto from = rows.begin() + static_cast<long>(t * s.batch);
    const std::vector<Row> part(from, rows.begin() + static_cast<long>(std::min(rows.size(), (t + 1) * s.batch)));
    if (!write_assignment(adir / ("task-" + std::to_string(t) + ".json"), meta, part, &err)) {
      std::fprintf(stderr, "spacemind campaign: %s\n", err.c_str());
      return s;
    }
  }
  std::string cmd = "exec '" + self_exe + "' campaign worker '" + sdir.parent_path().string() +
                    "' --worker slurm-${SLURM_ARRAY_JOB_ID}-${SLURM_ARRAY_TASK_ID} --assignment '" + adir.string() +
                    "'/task-${SLURM_ARRAY_TASK_ID}.json";
  for (const auto& a : worker_options(o)) cmd += " '" + a + "'";
  const std::string name = "spacemind-" + c.name + "-" + std::to_string(::getpid()) + "-" + std::to_string(number);
  const std::string script = "#!/bin/sh\n#SBATCH --job-name=" + name + "\n#SBATCH --array=0-" + std::to_string(s.tasks - 1) + "%" +
                             std::to_string(jobs) + "\n#SBATCH --ntasks=1\n#SBATCH --output=" + (sdir / "%A_%a.log").string() + "\n" + cmd +
                             "\n";
  const std::string file = (sdir / ("campaign-" + std::to_string(number) + ".sbatch")).string();
  if (!files::write_atomic(file, script, &err) || !files::write_atomic((sdir / "job").string(), "submitting " + name + "\n", &err)) {
    std::fprintf(stderr, "spacemind campaign: %s\n", err.c_str());
    return s;
  }
  std::string job = capture_stdout({"sbatch", "--parsable", file});
  job = job.substr(0, job.find_first_of(";\n"));
  if (job.empty() || job.find_first_not_of("0123456789") != std::string::npos) {
    std::fprintf(stderr, "spacemind campaign: sbatch did not take %s (is slurmctld up?)\n", file.c_str());
    return s;
  }
  files::write_atomic((sdir / "job").string(), job + "\n", &err);
  s.job = job;
  return s;
}

}  // namespace

int run_slurm(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const Parsed& o) {
  const int attempts = static_cast<int>(o.integer("retries", 2)) + 1;
  const fs::path sdir = out.dir / "slurm", results = sdir / "results";
  std::error_code ec;
  fs::create_directories(results, ec);
  for (const std::string& p : {self_exe, out.dir.string()})
    if (p.find('\'') != std::string::npos) {
      std::fprintf(stderr, "spacemind campaign: a path with a quote cannot go into a batch script: %s\n", p.c_str());
      return sm::exit_code::kUsage;
    }
  if (capture_stdout({"sbatch", "--version"}).empty()) {
    std::fprintf(stderr, "spacemind campaign: --executor slurm needs sbatch and squeue (Slurm's client commands) on PATH\n");
    return 1;
  }
  const json meta = db.meta().value("campaign", json::object());
  Progress pr(db);
  std::string job = slurm_find_job(sdir);
  if (!job.empty()) std::printf("campaign %s: following Slurm job %s, still in the queue\n", c.name.c_str(), job.c_str());
  // what a task of an earlier array handed back after its runner stopped; a row it left running
  // without a result was not finished (its task was cancelled or its runner killed): pending again
  merge_results(db, results, attempts);
  if (job.empty())
    for (const auto& r : db.running()) db.release(r.key);
  bool stopping = false, refused = false;
  // bounded: every array either finishes episodes or counts an infrastructure failure against each
  // episode it took (attempts), so the number of arrays is bounded by the attempts times the rounds
  const std::size_t max_submissions = static_cast<std::size_t>(attempts) * (c.episodes.size() + 1);
  // submissions are numbered on from an earlier runner's (an array task of it may still be waiting
  // to read its assignment: a file of it is never written again)
  int number = 0;
  for (const auto& e : fs::directory_iterator(sdir, ec))
    if (e.path().filename().string().rfind("submission-", 0) == 0)
      number = std::max(number, std::atoi(e.path().filename().string().substr(11).c_str()));
  for (std::size_t submitted = 0; !stopping && submitted <= max_submissions;) {
    if (job.empty()) {
      std::vector<Row> rows;
      while (auto r = db.claim_next((out.dir / "episodes").string(), -1)) rows.push_back(std::move(*r));
      if (rows.empty()) break;  // nothing ready: all done, or only what cannot become ready
      ++submitted;
      const Submission s = submit(self_exe, c, meta, sdir, rows, ++number, o);
      if (s.job.empty()) {
        for (const auto& r : rows) db.release(r.key);
        return 1;
      }
      job = s.job;
      std::printf("campaign %s: %zu episode(s) as Slurm job %s: %zu array task(s) of up to %zu, %d at once\n", c.name.c_str(), rows.size(),
                  job.c_str(), s.tasks, s.batch, static_cast<int>(o.integer("jobs", 1)));
      std::fflush(stdout);
    }
    while (!slurm_job_gone(job)) {
      for (int i = 0; i < 10 && !g_stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the queue: nothing to wait on
      refused = merge_results(db, results, attempts).refused > 0 || refused;
      pr.update(db);
      if ((g_stop || refused) && !stopping) {
        std::printf("campaign: stopping: cancelling Slurm job %s (%s; --resume continues)\n", job.c_str(),
                    refused ? "an episode was refused" : "its tasks release their episodes");
        std::fflush(stdout);
        capture_stdout({"scancel", job});
        stopping = true;
      }
    }
    merge_results(db, results, attempts);
    for (const auto& r : db.running()) {  // its task ended without handing it back
      if (stopping) {
        db.release(r.key);
        continue;
      }
      const std::string why = "its Slurm array task ended without a result (slurm/" + job + "_*.log)";
      db.infra_failure(r.key, why, attempts);
      std::fprintf(stderr, "campaign: %s: infrastructure failure: %s\n", r.key.c_str(), why.c_str());
    }
    job.clear();
    pr.update(db);
  }
  pr.update(db);
  if (refused) return sm::exit_code::kUsage;
  return finish_line(c, db, pr, stopping, false, false);
}

}  // namespace sm::cli::campaign_run
