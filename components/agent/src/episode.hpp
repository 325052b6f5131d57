// One episode as plain logic: the handshake with the services, the first observation, the visible
// tools, the routed skills and the episode's fixed prompts, then per step the observation, the
// memory context, the mode's decision (step.hpp), the guards, the records and the ending. It talks
// to the world only through the narrow interfaces below, so tests drive it with fakes and no DDS;
// the agent component (agent.cpp) implements them on the bus.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <smtypes/Agent.h>  // the IDL types it fills (data classes only, no DDS)
#include <smtypes/Common.h>
#include <smtypes/Housekeeping.h>
#include "spacemind/lidar/summary.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/vlm/client.hpp"
#include "step.hpp"

namespace sm::agent {

// A camera frame as the agent received it.
struct Observation {
  std::uint64_t stamp = 0;           // the backend's capture stamp
  std::int64_t arrival_wall_ns = 0;  // this host's wall clock when the frame reached the agent
  std::string name;
  vlm::Image image;
};

// Control's delta-v ledger as the agent reads it (a motion reply's "delta_v", or the ledger topic).
struct Ledger {
  double used = 0, budget = 0;  // budget 0 = none
  std::string unit = "m";
  unsigned motions = 0;
  std::uint64_t last_command_id = 0;
  static std::optional<Ledger> from_json(const json& j);  // nullopt unless used and unit are there
  json to_json() const;
};

// The camera, the LiDAR and the ledger.
class Observations {
 public:
  virtual ~Observations() = default;
  // A frame newer than `after` (0: any) within timeout_s; nullopt on timeout or abort.
  virtual std::optional<Observation> next(std::uint64_t after, double timeout_s) = 0;
  // The scan taken with the frame of this stamp (waiting briefly), else the latest; nullopt: none yet.
  virtual std::optional<lidar::Summary> lidar_for(std::uint64_t stamp) = 0;
  // Control's latest ledger, when one has been heard.
  virtual std::optional<Ledger> ledger() = 0;
};

// The tool endpoint (tools.Tools).
class ToolLayer {
 public:
  virtual ~ToolLayer() = default;
  virtual bool ready(double timeout_s) = 0;
  // The MCP tools/list result; nullopt when it failed or took longer than timeout_s (the first list
  // can wait for the tool layer to ask each backend).
  virtual std::optional<json> list(double timeout_s) = 0;
  virtual ToolOutcome call(const std::string& tool, const json& arguments) = 0;
};

// The episode memory (memory.Memory).
class MemoryService {
 public:
  virtual ~MemoryService() = default;
  virtual bool ready(double timeout_s) = 0;
  // The rendered context through a step; nullopt when memory did not answer.
  virtual std::optional<std::string> context(const std::string& episode_id, unsigned through_step) = 0;
};

// Skill routing (the skill gateway: routing and its fallback live only there).
struct RouteQuery {
  std::string episode_id, task, user_task, mode, tool_profile;
  std::vector<std::string> visible_tools;  // sorted
  bool declared_only = false;              // routing off: the task's declared skills
  double timeout_s = 0;                    // > 0: wait no longer than this (what the wall-clock bound leaves)
  std::vector<std::string> learned;        // the learned skills applied, "name@version" (the route's record lists them)
};
struct Route {
  std::string task_skill;
  std::vector<std::string> helpers;
  std::string reason;
  bool fallback_used = false;
  json to_json() const;
};
class SkillRouting {
 public:
  virtual ~SkillRouting() = default;
  virtual bool ready(double timeout_s) = 0;
  // nullopt: the gateway did not answer, or answered with an error (*error says which).
  virtual std::optional<Route> route(const RouteQuery& query, std::string* error) = 0;
};

// Where the episode's records and events go.
class EpisodeSink {
 public:
  virtual ~EpisodeSink() = default;
  virtual bool ready(double timeout_s) = 0;  // somebody records the steps
  virtual void step(::sm::StepRecord& record) = 0;
  virtual void status(::sm::EpisodeStatus& status) = 0;
  virtual void event(::sm::Severity severity, const std::string& id, const std::string& message) = 0;
  virtual void key_frame(unsigned step, const Observation& observation) = 0;
  virtual void count(const std::string& counter) = 0;
};

class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::chrono::steady_clock::time_point now() = 0;
};
class SteadyClock : public Clock {
 public:
  std::chrono::steady_clock::time_point now() override { return std::chrono::steady_clock::now(); }
};

struct EpisodeConfig {
  std::string task = "rendezvous-hold-front", user_task, mode = "standard";
  std::string satellite = "CAPSTONE", condition = "C1";
  std::string episode_id;    // required
  std::string tool_profile;  // empty: the task's default
  std::string model_alias;   // recorded
  std::string model_id;      // recorded: the name the endpoint serves
  int max_steps = 50;
  int sensing_warn_after = 3, sensing_limit = 5, no_action_limit = 5;
  double observation_timeout_s = 10, startup_timeout_s = 30;
  int keyframe_every = 10;
  bool route = true;      // false: the task's declared skills, without a routing call
  double max_wall_s = 0;  // > 0: the episode ends as wall_time_exceeded after this long
  // learned skills retrieved for this episode (self-evolution), in rank order, with their
  // retrieval scores: shown in every prompt of the episode (byte-identical within it) and recorded
  std::vector<skills::Skill> learned;
  std::vector<double> learned_scores;
};

struct Interfaces {
  vlm::Model& model;
  Observations& observations;
  ToolLayer& tools;
  MemoryService& memory;
  SkillRouting& routing;
  EpisodeSink& sink;
  Clock& clock;
};

// The status of an episode that ended before the runner could end it (an internal error).
::sm::EpisodeStatus aborted_status(const EpisodeConfig& config, const std::string& detail);

class EpisodeRunner {
 public:
  EpisodeRunner(EpisodeConfig config, const skills::Manifest& manifest, const std::vector<skills::Skill>& catalogue,
                const tools::ToolProfiles& profiles, Interfaces io);
  // Runs the episode to its end and returns the final status (also given to the sink). `abort`
  // may be set from another thread; the episode then ends as aborted at the next wait.
  ::sm::EpisodeStatus run(const std::atomic<bool>& abort);

 private:
  // What the start established, for the steps.
  struct Setup {
    Observation first;
    const skills::TaskSpec* spec = nullptr;  // nullptr: a free task
    std::string profile_name, user_task;
    const tools::ToolProfile* profile = nullptr;
    json mcp_tools = json::array();
    std::vector<std::string> visible;
    Route route;
    ModePrompts prompts;
    json start;  // the starting status's summary: route, profile, model, prompt hash, learned skills
  };
  // What the step loop carries from step to step.
  struct Loop {
    Observation obs;
    bool have_obs = true, fresh = false;  // have_obs: the observation stands (nothing moved)
    std::uint64_t after = 0;              // the next observation must be newer than this
    std::optional<lidar::Summary> lidar;  // of the step's observation
    int sensing_run = 0, idle_run = 0;
    std::string last_sensing_tool;
    std::size_t prompt_bytes_total = 0;
    std::chrono::steady_clock::time_point t_prev_ready;
    double prev_model_s = 0, prev_tool_s = 0, prev_client_s = 0;
    struct {
      double overhead_s = 0, tool_s = 0, client_s = 0, observe_s = 0, capture_s = 0;
    } timing;  // this step's overhead figures (StepRecord)
    json summary;
    std::size_t mean_prompt(unsigned steps) const { return prompt_bytes_total / static_cast<std::size_t>(std::max(1u, steps)); }
  };
  // The phases of run(); each returns the episode's end when it ends there.
  std::optional<::sm::EpisodeStatus> wait_for_services();
  std::optional<::sm::EpisodeStatus> first_observation(const std::atomic<bool>& abort, Setup& setup);
  std::optional<::sm::EpisodeStatus> visible_tools(Setup& setup);
  std::optional<::sm::EpisodeStatus> route_and_prompts(Setup& setup);
  void announce(Setup& setup);
  ::sm::EpisodeStatus steps(const std::atomic<bool>& abort, Setup& setup);
  std::optional<::sm::EpisodeStatus> observe(const std::atomic<bool>& abort, Loop& loop);
  StepInput step_input(const Setup& setup, Loop& loop, unsigned step);
  ::sm::StepRecord record(const Setup& setup, const Loop& loop, const StepResult& r, unsigned step) const;
  std::optional<::sm::EpisodeStatus> act(const Setup& setup, Loop& loop, const StepResult& r, const StepInput& si);
  // The bounds, from the start t0_.
  double startup_left() const;
  bool over_time() const;
  double wall_left() const;
  ::sm::EpisodeStatus wall_exceeded(json summary);
  ::sm::EpisodeStatus aborted(const std::string& detail, json summary);

  ::sm::EpisodeStatus finish(::sm::EpisodeState state, const std::string& failure, const std::string& detail, json summary);
  ::sm::EpisodeStatus make_status(::sm::EpisodeState state, unsigned step, const std::string& failure, const json& summary) const;
  json inspection_report(const ModePrompts& prompts, const StepInput& si, const std::string& reason);

  EpisodeConfig cfg_;
  const skills::Manifest& manifest_;
  const std::vector<skills::Skill>& catalogue_;
  const tools::ToolProfiles& profiles_;
  Interfaces io_;
  unsigned step_ = 0;
  std::uint64_t last_obs_stamp_ = 0;
  std::optional<Ledger> ledger_;
  std::chrono::steady_clock::time_point t0_;  // the episode's start
};

}  // namespace sm::agent
