// The campaign's progress lines and closing line, from the database (campaign_run.hpp).
#include <cmath>
#include <cstdio>

#include "campaign_run.hpp"
#include "spacemind/exit_codes.hpp"

namespace sm::cli::campaign_run {

Progress::Progress(ResultsDb& db) {
  for (const auto& r : db.rows()) {
    if (r.state == "done" || r.state == "infra_failed") ended.insert(r.key), ++position;
    infra[r.key] = r.infra_attempts;
  }
}

void Progress::update(ResultsDb& db) {
  for (const auto& r : db.rows()) {
    if (r.infra_attempts > infra[r.key]) {
      infra[r.key] = r.infra_attempts;
      if (r.state == "infra_failed" && ended.insert(r.key).second) ++position;
      line(db, r, "INFRASTRUCTURE FAILURE (" + r.infra_error + ")" + (r.state == "pending" ? "; to be retried" : ""));
      continue;
    }
    if (r.state != "done" || !ended.insert(r.key).second) continue;
    ++finished_here;
    ++position;
    std::string what = r.success.value_or(false) ? "SUCCESS" : "FAILURE " + (r.failure.empty() ? std::string("?") : r.failure);
    if (r.distance_m) {
      char b[48];
      std::snprintf(b, sizeof b, " %.2f m", *r.distance_m);
      what += b;
    }
    if (r.inspection_score) what += " score " + std::to_string(static_cast<int>(*r.inspection_score));
    line(db, r, what + ", " + std::to_string(r.steps_taken) + " steps");
  }
}
void Progress::line(ResultsDb& db, const Row& r, const std::string& what) {
  const auto k = db.counts();
  const double el = now_s() - t0;
  const double rate = finished_here > 0 ? finished_here / el : 0;
  const std::size_t left = k.pending + k.running;
  std::printf("[%4zu/%zu] %-58s %s\n           %zu/%zu succeeded (%s) | infra failures %zu | %.1f episodes/min | ETA %s\n", position,
              k.total, r.key.c_str(), what.c_str(), k.successes, k.done,
              k.done ? (std::to_string(static_cast<int>(std::lround(100.0 * k.successes / k.done))) + "%").c_str() : "-", k.infra_failed,
              rate * 60, rate > 0 ? hms(left / rate).c_str() : "-");
  std::fflush(stdout);
}

int finish_line(const Campaign& c, ResultsDb& db, const Progress& pr, bool stopped, bool config_error, bool limited) {
  const auto k = db.counts();
  const double el = now_s() - pr.t0;
  std::printf("campaign %s: %zu/%zu done, %zu succeeded, %zu infrastructure failure(s), %zu pending; %s wall, %.1f episodes/min\n",
              c.name.c_str(), k.done, k.total, k.successes, k.infra_failed, k.pending, hms(el).c_str(),
              pr.finished_here && el > 0 ? 60.0 * pr.finished_here / el : 0.0);
  if (config_error) return sm::exit_code::kUsage;
  if (stopped) {
    std::printf("campaign: stopped; `spacemind campaign run %s --resume` continues\n", c.file.c_str());
    return sm::exit_code::kInterrupted;
  }
  return k.infra_failed || (k.pending && !limited) ? 2 : 0;
}

}  // namespace sm::cli::campaign_run
