#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>

#include "campaign_run.hpp"
#include "child_process.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/exit_codes.hpp"

namespace sm::cli::campaign_run {

// --executor slurm: the campaign as a Slurm job array; each array task is one worker (a warm batch of
// --batch episodes, or one episode each with --cold), writing into the same database. The runner
// shows progress from the database until the array is gone, submits the retries of
// infrastructure failures as another array, and on Ctrl-C cancels the array (its tasks release
// their episodes). A runner that was killed finds its array again (slurm/job) on --resume.
bool slurm_job_alive(const std::string& job) {
  return !job.empty() && !capture_stdout({"squeue", "--noheader", "--jobs", job, "--format", "%i"}).empty();
}

int run_slurm(const std::string& self_exe, const Campaign& c, const Out& out, ResultsDb& db, const Parsed& o) {
  const int jobs = static_cast<int>(o.integer("jobs", 1));
  const int rounds = static_cast<int>(o.integer("retries", 2)) + 1;
  const fs::path sdir = out.dir / "slurm";
  std::error_code ec;
  fs::create_directories(sdir, ec);
  for (const std::string& p : {self_exe, out.dir.string()})
    if (p.find('\'') != std::string::npos) {
      std::fprintf(stderr, "spacemind campaign: a path with a quote cannot go into a batch script: %s\n", p.c_str());
      return sm::exit_code::kUsage;
    }
  if (capture_stdout({"sbatch", "--version"}).empty()) {
    std::fprintf(stderr, "spacemind campaign: --executor slurm needs sbatch and squeue (Slurm's client commands) on PATH\n");
    return 1;
  }
  Progress pr(db);
  std::string job;
  {
    std::ifstream in(sdir / "job");
    std::getline(in, job);
    if (!slurm_job_alive(job))
      job.clear();
    else
      std::printf("campaign %s: following Slurm job %s, still in the queue\n", c.name.c_str(), job.c_str());
  }
  bool stopping = false;
  for (int submitted = 0; !stopping;) {
    if (job.empty()) {
      const auto k = db.counts();
      if (k.pending == 0 || submitted >= rounds) break;
      const std::size_t batch = o.has("batch")  ? static_cast<std::size_t>(o.integer("batch"))
                                : o.has("cold") ? 1
                                                : (k.pending + jobs - 1) / jobs;
      const std::size_t tasks = (k.pending + batch - 1) / batch;
      std::string cmd = "exec '" + self_exe + "' campaign worker '" + out.dir.string() +
                        "' --worker slurm-${SLURM_ARRAY_JOB_ID}-${SLURM_ARRAY_TASK_ID} --max-episodes " + std::to_string(batch);
      for (const auto& a : worker_options(o)) cmd += " '" + a + "'";
      const std::string script = "#!/bin/sh\n#SBATCH --job-name=spacemind-" + c.name + "\n#SBATCH --array=0-" + std::to_string(tasks - 1) +
                                 "%" + std::to_string(jobs) + "\n#SBATCH --ntasks=1\n#SBATCH --output=" + (sdir / "%A_%a.log").string() +
                                 "\n" + cmd + "\n";
      std::string werr;
      const std::string file = (sdir / ("campaign-" + std::to_string(submitted + 1) + ".sbatch")).string();
      if (!files::write_atomic(file, script, &werr)) {
        std::fprintf(stderr, "spacemind campaign: %s\n", werr.c_str());
        return 1;
      }
      job = capture_stdout({"sbatch", "--parsable", file});
      job = job.substr(0, job.find(';'));
      if (job.empty() || job.find_first_not_of("0123456789") != std::string::npos) {
        std::fprintf(stderr, "spacemind campaign: sbatch did not take %s (is slurmctld up?)\n", file.c_str());
        return 1;
      }
      files::write_atomic((sdir / "job").string(), job + "\n", &werr);
      ++submitted;
      std::printf("campaign %s: %zu pending episode(s) as Slurm job %s: %zu array task(s) of up to %zu, %d at once\n", c.name.c_str(),
                  k.pending, job.c_str(), tasks, batch, jobs);
      std::fflush(stdout);
    }
    while (slurm_job_alive(job)) {
      for (int i = 0; i < 10 && !g_stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the queue: nothing to wait on
      pr.update(db);
      if (g_stop && !stopping) {
        std::printf("campaign: stopping: cancelling Slurm job %s (its tasks release their episodes; --resume continues)\n", job.c_str());
        std::fflush(stdout);
        capture_stdout({"scancel", job});
        stopping = true;
      }
    }
    job.clear();
    pr.update(db);
  }
  for (const auto& r : db.running()) db.release(r.key);  // a task killed mid-episode
  pr.update(db);
  return finish_line(c, db, pr, stopping, false, false);
}

}  // namespace sm::cli::campaign_run
