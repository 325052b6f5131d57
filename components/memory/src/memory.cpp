#include "memory.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <set>

namespace sm::memory {

namespace {

std::string shorten(std::string s, std::size_t n) {
  for (auto& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  std::string out;
  for (char c : s)
    if (!(c == ' ' && !out.empty() && out.back() == ' ')) out += c;
  if (out.size() > n) out = out.substr(0, n - 3) + "...";
  return out;
}

std::string num(double v, int dp = 1) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", dp, v);
  return b;
}

double arg(const nlohmann::json& j, const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<double>() : 0.0; }

}  // namespace

void EpisodeMemory::add(StepView s) { steps_.push_back(std::move(s)); }

std::string EpisodeMemory::detail(const StepView& s) const {
  std::string line = "Step " + std::to_string(s.step) + ": ";
  if (s.tool.empty())
    line += "no action (hold)";
  else
    line += s.tool + " " + s.arguments_json;
  if (!s.result_text.empty()) line += std::string(s.tool_ok ? " -> " : " -> REFUSED/FAILED: ") + shorten(s.result_text, max_text_);
  if (s.range_m) line += " | LiDAR nearest " + num(*s.range_m, 2) + " m";
  if (!s.reasoning.empty()) line += " | reasoning: " + shorten(s.reasoning, max_text_ / 2);
  return line;
}

std::string EpisodeMemory::summarize_range(std::size_t from, std::size_t n) const {
  if (n <= from || n > steps_.size()) return "";
  double fwd = 0, lat = 0, vert = 0, pitch = 0, yaw = 0, roll = 0;
  int moves = 0, turns = 0, holds = 0, refused = 0;
  std::vector<std::string> sensing, refusals;
  std::set<std::string> sensed;
  std::optional<double> first_range, last_range;
  unsigned first_step = steps_[from].step, last_step = steps_[n - 1].step;
  for (std::size_t i = from; i < n; ++i) {
    const auto& s = steps_[i];
    if (s.range_m) {
      if (!first_range) first_range = s.range_m;
      last_range = s.range_m;
    }
    if (s.tool.empty()) {
      ++holds;
      continue;
    }
    if (!s.tool_ok) {
      ++refused;
      if (refusals.size() < 3)
        refusals.push_back("step " + std::to_string(s.step) + " " + s.tool + " (" + shorten(s.result_text, 80) + ")");
      continue;
    }
    auto a = nlohmann::json::parse(s.arguments_json, nullptr, false);
    if (a.is_discarded()) a = nlohmann::json::object();
    if (s.tool == "set_position") {
      ++moves;
      fwd += arg(a, "dx"), lat += arg(a, "dy"), vert += arg(a, "dz");
    } else if (s.tool == "set_attitude") {
      ++turns;
      pitch += arg(a, "dpitch"), roll += arg(a, "droll"), yaw += arg(a, "dyaw");
    } else if (s.tool != "terminate_navigation") {
      sensing.push_back(s.tool);
      sensed.insert(s.tool);
    }
  }
  std::string out = "Summary of steps " + std::to_string(first_step) + "-" + std::to_string(last_step) + ":\n";
  out += "- " + std::to_string(moves) + " translation(s), net dx " + num(fwd) + " m, dy " + num(lat) + " m, dz " + num(vert) + " m; " +
         std::to_string(turns) + " attitude change(s), net dpitch " + num(pitch) + " deg, droll " + num(roll) + " deg, dyaw " + num(yaw) +
         " deg.\n";
  if (!sensing.empty()) {
    std::string names;
    for (const auto& t : sensed) names += (names.empty() ? "" : ", ") + t;
    out += "- " + std::to_string(sensing.size()) + " sensing call(s): " + names + ".\n";
  }
  if (first_range && last_range)
    out += "- LiDAR nearest surface went from " + num(*first_range, 2) + " m to " + num(*last_range, 2) + " m.\n";
  if (holds) out += "- " + std::to_string(holds) + " step(s) without an action.\n";
  if (refused) {
    out += "- " + std::to_string(refused) + " refused or failed call(s)";
    for (std::size_t i = 0; i < refusals.size(); ++i) out += (i ? "; " : ": ") + refusals[i];
    out += ".\n";
  }
  return out;
}

std::string EpisodeMemory::render(const std::string& head_summary, std::size_t head_covers) const {
  if (steps_.empty()) return "";
  const std::size_t older = summarized_count();
  std::string out = "[Memory]\n";
  if (head_covers > 0 && head_covers <= older) {
    out += head_summary;
    out += summarize_range(head_covers, older);
  } else if (older) {
    out += summarize(older);
  }
  out += "Recent steps:\n";
  for (std::size_t i = older; i < steps_.size(); ++i) out += detail(steps_[i]) + "\n";
  return out;
}

}  // namespace sm::memory
