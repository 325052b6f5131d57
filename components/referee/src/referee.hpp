// The referee as plain logic: judges an episode from hidden truth, which nothing else in the
// system sees. Deterministic. Geometry decides: the agent's words never change a verdict; they are
// kept as its self-report, and an agent that says "done" on a failure is flagged as overclaiming.
#pragma once

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::referee {

using nlohmann::json;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Truth {
  std::uint64_t stamp_ns = 0;
  double surface_distance_m = kNaN;  // camera to surface; NaN when the backend has no geometry
  double servicer[3] = {0, 0, 0};    // body centre, world frame (target at the origin, z down)
  double relative[3] = {0, 0, 0};    // the target's origin in the camera frame (x forward)
  long collision_count = -1;         // -1: the backend does not say
  bool collision_known = false;      // the backend reports contacts at all
};

// ------------------------------------------------------------------ inspection truth

// The reference's labels (benchmark_annotation_template.json -> satellites.<name>.inspection_labels).
struct InspectionLabels {
  std::string type, name_or_mission, function, status, visual_appearance;
  std::vector<std::string> key_components;
};
// One satellite of an annotation file: the labels, and SpaceMind's machine-checkable additions
// (the part classes as rendered, with counts, and the anomaly variants the simulator can show).
struct AnnotatedSatellite {
  InspectionLabels labels;
  std::map<std::string, int> component_counts;  // part class -> count (the bus excluded)
  struct Variant {
    std::string status, condition;  // condition: damaged | tumbling
    std::map<std::string, int> component_counts;
  };
  std::map<std::string, Variant> variants;
};
// Loads an annotation file in the template's schema ({"satellites": {NAME: {"inspection_labels":
// {...}, ...}}}); the reference's own template loads too. Throws std::runtime_error naming the file
// and the field.
std::map<std::string, AnnotatedSatellite> load_annotations(const std::string& path);

// What an inspection is scored against, for one satellite in one variant ("" = nominal).
struct InspectionTruth {
  std::string name, variant;
  InspectionLabels labels;
  std::string condition = "nominal";  // nominal | damaged | tumbling
  std::vector<std::pair<std::string, int>> components;
};
InspectionTruth inspection_truth(const std::map<std::string, AnnotatedSatellite>& annotations, const std::string& satellite,
                                 const std::string& variant);

struct InspectionScore {
  double total = 0;
  json breakdown;  // type, components, appearance, function, status (+ component_detail)
  std::string reason;
};
// Rubric (the reference's weights): type 20, components 30 (per class: named 2, right count +3;
// scaled to 30), appearance 20, function 15, status 15 (the condition must be the one seen).
InspectionScore score_inspection(const json& report, const InspectionTruth& truth);
// "" when each of the five fields says something (at least two words, not a placeholder), else
// which field does not.
std::string incomplete_field(const json& report);

// ------------------------------------------------------------------ the verdict

struct EpisodeFacts {
  std::string task, evaluation_profile;  // final_distance_band_success | final_cone_position_success | inspection_diagnosis_model_score
  bool terminated = false;               // the agent called terminate_navigation
  std::string termination_reason;
  std::string agent_failure;  // the agent's own ending when it did not terminate: timeout, no_tool_calls, aborted, ...
  std::string agent_detail;
  unsigned steps = 0;
  double delta_v_used = 0, delta_v_budget = 0;  // control's ledger; budget 0 = none
  std::string delta_v_unit = "m";               // "m" (kinematic) or "m/s" (orbital)
  std::optional<Truth> final_truth;             // the newest truth seen
  std::uint64_t truth_needed_after_ns = 0;      // truth must be at least this new: the last command and observation
  std::optional<double> lidar_nearest_m;        // the nearest return of a scan as new as that, for contract-only truth
  std::optional<long> collisions;               // contacts during the episode; nullopt: the backend does not say
  json report;                                  // inspection: the five-field report (null otherwise)
};

struct Verdict {
  bool success = false;
  std::string failure;  // collision, timeout, truth_stale, no_distance, overshoot, out_of_band, out_of_view,
                        // incomplete_report, delta_v_exceeded, no_tool_calls, aborted, ...
  std::string detail;
  double final_surface_distance_m = kNaN;
  std::string distance_source;  // "truth_surface" | "lidar_nearest" | ""
  double inspection_score = kNaN;
  json inspection_breakdown;
  bool self_reported_success = false;  // the agent terminated saying it was done
  bool overclaim = false;              // ... and the referee says it failed
  json to_json(const EpisodeFacts& f) const;
};

// Band and cone limits (reference protocol): distance band 1-3 m; fly-around 3-7 m from the centre,
// within 45 deg of straight overhead; inspection with the target in view (its centre within
// view_half_angle_deg of the boresight) and at most inspection_max_m from its surface.
struct Limits {
  double band_min_m = 1.0, band_max_m = 3.0;
  double cone_min_m = 3.0, cone_max_m = 7.0, cone_half_angle_deg = 45.0;
  double inspection_max_m = 8.0, view_half_angle_deg = 20.0;
  // As the verdict records them, with the truth wait and the stamp truth had to be newer than.
  json to_json(double truth_wait_s, std::uint64_t truth_newer_than_ns) const;
};

// What produced the numbers, for the verdict: the protocol (libs/protocol) and the rows of the
// paper's it applied, the initial conditions' variant, the delta-v metric, the inspection scorer.
json produced_by(const std::string& protocol, const std::string& condition_set, const EpisodeFacts& f, const std::string& judge);
Verdict judge(const EpisodeFacts& facts, const InspectionTruth* truth = nullptr, const Limits& limits = {});

// Words in a termination reason with which the agent admits failure ("target lost", "abort", ...).
// Used only to classify its self-report, never the verdict.
bool reason_admits_failure(const std::string& reason);

}  // namespace sm::referee
