// Hierarchical episode memory as plain logic: the last N steps in detail plus a rule-based
// long-term summary of the older ones, rendered into each model call.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace sm::memory {

struct StepView {
  unsigned step = 0;
  std::string tool;  // empty: no tool executed (hold)
  std::string arguments_json;
  std::string result_text;
  std::string reasoning;
  bool tool_ok = true;
  std::optional<double> range_m;
};

class EpisodeMemory {
 public:
  explicit EpisodeMemory(std::size_t detailed_steps = 8, std::size_t max_text = 600) : detailed_(detailed_steps), max_text_(max_text) {}
  void add(StepView s);
  unsigned last_step() const { return steps_.empty() ? 0 : steps_.back().step; }
  std::size_t size() const { return steps_.size(); }
  // "" before the first step. head_summary (e.g. a model's summary) stands for the first
  // head_covers steps; the rest of the older steps get the rule-based summary.
  std::string render(const std::string& head_summary = "", std::size_t head_covers = 0) const;
  std::size_t detailed_count() const { return std::min(detailed_, steps_.size()); }
  std::size_t summarized_count() const { return steps_.size() - detailed_count(); }
  // The long-term summary of steps [0, n) / [from, to) (rule-based).
  std::string summarize(std::size_t n) const { return summarize_range(0, n); }
  std::string summarize_range(std::size_t from, std::size_t to) const;

 private:
  std::string detail(const StepView& s) const;
  std::size_t detailed_, max_text_;
  std::vector<StepView> steps_;
};

}  // namespace sm::memory
