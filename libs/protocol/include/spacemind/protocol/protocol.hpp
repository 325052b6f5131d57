// Which semantics an episode's numbers follow: `paper` (the SpaceMind paper's experiments; the
// reference code's where the paper is silent) or `spacemind` (this project's defaults). One
// deployment and campaign arg, `protocol`, chooses; summary.json, the results database and every
// report say which. The README's differences table has a row, and a test, per difference.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sm::protocol {

enum class Protocol { Spacemind, Paper };

inline std::optional<Protocol> parse(std::string_view s) {
  if (s == "spacemind") return Protocol::Spacemind;
  if (s == "paper") return Protocol::Paper;
  return std::nullopt;
}
inline const char* name(Protocol p) { return p == Protocol::Paper ? "paper" : "spacemind"; }

// The rows of the README's differences table that `paper` applies in this build; every other row
// still runs as `spacemind` under either protocol (a summary records this list, so a number never
// claims more of the paper's protocol than produced it).
inline const std::vector<std::string>& paper_rows() {
  static const std::vector<std::string> rows = {"initial_conditions", "delta_v", "knowledge", "motion_envelope"};
  return rows;
}

// The initial conditions C1-C3 (config/sim/scenarios.json, condition_sets): `paper`, as the paper
// defines them (C2 far offset and underexposed, C3 reverse offset and overexposed, for every
// simulated task), or `reference-code`, as the reference's runner sets them (exposure only for the
// inspection). An empty choice means the protocol's own: paper -> paper, spacemind -> reference-code
// (our default, unchanged).
inline constexpr const char* kPaperConditions = "paper";
inline constexpr const char* kReferenceCodeConditions = "reference-code";
inline std::string condition_set(Protocol p, const std::string& chosen) {
  if (!chosen.empty()) return chosen;
  return p == Protocol::Paper ? kPaperConditions : kReferenceCodeConditions;
}

}  // namespace sm::protocol
