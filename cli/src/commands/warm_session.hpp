// Warm episodes: one deployment stays up and flies episode after episode. For each episode the
// session resolves the deployment file with the episode's args (the one mapping from args to
// component params and the backend's options), and then, over the housekeeping command service:
//   1. the Redis gateway's begin_episode carries the simulator service's options: the backend
//      resets its scene (the Redis contract's scene-reset extension) and answers;
//   2. every other component's begin_episode sets the params that changed and drops what belonged
//      to the last episode (samples stamped before the begin);
//   3. the agent's begin_episode starts the episode; the referee's verdict ends it (with a
//      learned-skill workspace, the evolution component's MutationRecord for it: the next episode
//      of the group must find what this one taught).
// Whatever cannot change on a running deployment (a fixed param, a value that needs a service's
// port, another service's command, a component the new args add or remove) relaunches it: that
// episode starts cold. A deployment that stops, or an episode that never gets its verdict, is an
// infrastructure failure, and the next episode gets a fresh deployment.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <string>

namespace sm::cli {

struct EpisodeRequest {
  std::string episode_id;
  std::string folder;                       // the episode's folder (episode_dir)
  std::map<std::string, std::string> args;  // deployment args (episode_id and episode_dir are set from the above)
  double timeout_s = 1920;                  // from the begin to the verdict
};

struct EpisodeOutcome {
  enum class Kind { Finished, Refused, InfraFailure, Interrupted };
  Kind kind = Kind::InfraFailure;
  std::string why;         // Refused / InfraFailure: what happened
  double begun_s = 0;      // unix seconds: the episode's begin (its deployment's launch, when it needed one)
  double ended_s = 0;      // the verdict, with summary.json and steps.jsonl complete
  bool launched = false;   // this episode (re)launched the deployment
  double launch_s = 0;     // how long that took, to every component answering
  bool reflected = false;  // self-evolution (learned_workspace set): the episode's MutationRecord came
};

class WarmSession {
 public:
  // self_exe: the spacemind binary; domain: this session's DDS domain (lease_fd: its lease, kept by
  // the deployment); log: the deployment's log (appended, one section per launch).
  WarmSession(std::string self_exe, std::string deployment_file, int domain, int lease_fd, std::string log);
  ~WarmSession();  // stops the deployment
  WarmSession(const WarmSession&) = delete;
  WarmSession& operator=(const WarmSession&) = delete;

  // Runs one episode; returns when it has its verdict, failed, or stop became true.
  EpisodeOutcome run(const EpisodeRequest& request, const std::atomic<bool>& stop);
  // Stops the deployment (SIGINT, then SIGKILL after 30 s); the next run() relaunches it.
  void shutdown();
  int launches() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace sm::cli
