// The referee as plain logic: scores an episode from hidden truth (the simulator's geometry and
// part list), which nothing else in the system sees. Deterministic.
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::referee {

using nlohmann::json;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Truth {
  std::uint64_t stamp_ns = 0;
  double surface_distance_m = kNaN;  // camera to surface
  double servicer[3] = {0, 0, 0};    // body centre, world frame (target at the origin, z down)
  long collision_count = -1;
};

// Ground truth for inspection scoring, built from the simulator's model and the mission's knowledge.
struct InspectionTruth {
  std::string name, type, function, status = "intact", appearance;
  std::vector<std::pair<std::string, int>> components;  // part class -> count (the bus body excluded)
};
// satellites.json (the simulator's part list) + config/knowledge/<name>.json (type, mission).
InspectionTruth inspection_truth(const std::string& satellite, const std::string& satellites_file, const std::string& knowledge_dir);

struct InspectionScore {
  double total = 0;
  json breakdown;  // type, components, appearance, function, status
  std::string reason;
};
// Rubric: type 20, components 30 (per class: named 3, right count 2; capped), appearance 20,
// function 15, status 15. report = {type, components, appearance, function, status} strings.
InspectionScore score_inspection(const json& report, const InspectionTruth& truth);

struct EpisodeFacts {
  std::string task, evaluation_profile;  // final_distance_band_success | final_cone_position_success | inspection_diagnosis_model_score
  bool terminated = false;               // the agent called terminate_navigation
  std::string termination_reason;
  std::string agent_failure;             // the agent's own ending when it did not terminate: timeout, no_tool_calls, aborted
  std::string agent_detail;
  unsigned steps = 0;
  double delta_v_used = 0, delta_v_budget = 0;  // control's ledger; budget 0 = none
  std::string delta_v_unit = "m";              // "m" (kinematic) or "m/s" (orbital)
  std::optional<Truth> final_truth;
  long collisions = 0;                   // the largest collision count seen
  json report;                           // inspection: the five-field report (null otherwise)
};

struct Verdict {
  bool success = false;
  std::string failure;  // collision, timeout, target_lost, overshoot, out_of_band, delta_v_exceeded, no_tool_calls, aborted
  std::string detail;
  double final_surface_distance_m = kNaN;
  double inspection_score = kNaN;
  json inspection_breakdown;
  json to_json(const EpisodeFacts& f) const;
};

// Band and cone limits (reference protocol): distance band 1-3 m; fly-around 3-7 m from the centre,
// within 45 deg of straight overhead.
struct Limits {
  double band_min_m = 1.0, band_max_m = 3.0;
  double cone_min_m = 3.0, cone_max_m = 7.0, cone_half_angle_deg = 45.0;
};
Verdict judge(const EpisodeFacts& facts, const InspectionTruth* truth = nullptr, const Limits& limits = {});

// Failure markers in a termination reason (case-insensitive) that make it a failure.
bool reason_admits_failure(const std::string& reason);

}  // namespace sm::referee
