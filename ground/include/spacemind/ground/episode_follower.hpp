// Follows one episode from the ground, on Cyclone DDS (the ground vendor) as any ground console
// would: the episode's start (routed skills), each step record and the referee's verdict. Used by
// `spacemind run` to print an episode as it flies. No DDS types in this header.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace sm::ground {

struct FollowedStep {
  unsigned step = 0;
  std::string tool, arguments_json;
  double range_m = 0;  // NaN when unknown
  bool tool_ok = false;
};

struct FollowedVerdict {
  bool success = false;
  std::string failure, detail;
  unsigned steps = 0;
  double final_surface_distance_m = 0, inspection_score = 0;  // NaN when unknown / not an inspection
  double delta_v_used = 0;
  std::string delta_v_unit;
};

// A self-evolution proposal for the followed episode, as the evolution component published it.
struct FollowedMutation {
  std::string action, skill, parent, reason, gate_result;
  unsigned version = 0;
  bool applied = false;
};

class EpisodeFollower {
 public:
  struct Callbacks {
    std::function<void(const std::string& summary_json)>
        on_start;  // each status's summary (route, tool profile, model), from the first seen
    std::function<void(const FollowedStep&)> on_step;
    std::function<void(const FollowedMutation&)> on_mutation;  // self-evolution, after the verdict
  };
  // Joins `domain` (transport from $CYCLONEDDS_URI) and follows the episode named episode_id.
  // Throws std::runtime_error when Cyclone DDS cannot start.
  EpisodeFollower(int domain, std::string episode_id, Callbacks callbacks);
  ~EpisodeFollower();
  EpisodeFollower(const EpisodeFollower&) = delete;
  EpisodeFollower& operator=(const EpisodeFollower&) = delete;

  // Handles what has arrived, waiting up to `wait` for more; the verdict once it is in.
  std::optional<FollowedVerdict> poll(std::chrono::milliseconds wait);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sm::ground
