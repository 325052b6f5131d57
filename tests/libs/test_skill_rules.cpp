// Issue 25 item 6: the skills the paper's results rest on state the reference's rules, in our
// words: each rule's quantities must be in the shipped text (a rewrite that drops one fails here).
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "support/test_support.hpp"

namespace {

struct Rule {
  const char* what;
  std::vector<const char*> must_say;  // each in the skill's text
};

}  // namespace

TEST(SkillRules, TheSkillsTheResultsRestOnStateTheReferencesQuantities) {
  const std::map<std::string, std::vector<Rule>> rules = {
      {"core-foundation",
       {{"one tool per step", {"One tool call per step"}},
        {"relative angles 10-30 deg a step, at most 45", {"10-30 degrees a step", "never more than 45"}},
        {"sense then act, at most two same sensing calls", {"at most two sensing calls of the same tool in a row"}},
        {"three repeats without progress", {"Three attempts of the same kind without progress"}},
        {"a fresh x < 0 is an overshoot", {"(x < 0) means you overshot"}},
        {"no invented tools", {"Use only the tools you are given"}}}},
      {"distance-strategy",
       {{"20 % of the range, with the examples",
         {"20 % of the range", "80 m gives 16 m", "50 m gives 10 m", "20 m gives 4 m", "8 m gives 1.6 m"}},
        {"no fixed 2 m step", {"do not repeat a fixed 2 m step"}},
        {"two translations per measurement", {"At most two translations on one range measurement"}},
        {"fresh range inside 3 m", {"Inside 3 m: a fresh range before every translation"}},
        {"two equal readings confirm", {"Two equal readings in a row confirm the range"}}}},
      {"target-recovery",
       {{"P1 undo the last action", {"1. Undo the last action"}},
        {"P2 10-15 deg towards the last side", {"2. Still not in view: turn 10-15 degrees towards the side where it was last seen"}},
        {"P3 +-90 deg yaw sweep past the loss heading, then +-15 deg pitch",
         {"to 90 degrees on each side of the heading where it was lost", "pitch 15 degrees up and 15 degrees down"}},
        {"then target lost", {"terminate with the reason \"target lost\""}}}},
      {"task-search-approach",
       {{"15-30 deg steps over +-90 with the arithmetic",
         {"15-30 degrees a step", "three turns of +30 to reach +90", "six turns of -30 to reach -90"}},
        {"stop at the first sight, centre first", {"Stop sweeping as soon as the target or any LiDAR return appears"}},
        {"never restart the full sweep", {"never restart the full sweep", "reverse the last motion"}},
        {"abort as target lost", {"terminate with the reason \"target lost\""}}}},
      {"lab-task-search-approach",
       {{"15 deg steps, +90 in six, -90 in twelve", {"15 degrees a step to +90 (six turns), then to -90 (twelve turns)"}},
        {"back off 0.10 m, one more sweep, then terminate", {"back off 0.10 m and sweep once more", "\"target lost\""}},
        {"thirds rule", {"left third of the image turn dyaw -10", "right third dyaw +10"}},
        {"first forward step 0.05 m, no 30 deg turns while visible", {"the first forward step 0.05 m", "Never turn 30 degrees or more"}}}},
      {"lab-target-recovery",
       {{"undo, 15 deg towards the last side, +-90 sweep, never forward blind",
         {"undo the last motion", "15 degrees towards the side where it was last seen", "at most 90 degrees each way",
          "never drive forward while the mock-up is not visible"}}}},
  };
  for (const auto& [skill, list] : rules) {
    const std::string text = sm::test::read_file(sm::test::source_dir() + "/skills/" + skill + "/SKILL.md");
    ASSERT_FALSE(text.empty()) << skill << ": no SKILL.md";
    for (const auto& r : list)
      for (const char* s : r.must_say) EXPECT_NE(text.find(s), std::string::npos) << skill << ": the rule '" << r.what << "' lacks: " << s;
  }
}
