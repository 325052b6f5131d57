// SKILL.md loading: the reference's catalogues unmodified (skipped without ../shared), and every
// malformed file rejected with its file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "spacemind/skills/skill.hpp"
#include "support/test_support.hpp"

using namespace sm::skills;
namespace fs = std::filesystem;

namespace {

std::string shared_dir() { return sm::test::source_dir() + "/../shared"; }

TEST(SkillCatalogue, LoadsTheReferenceCataloguesUnmodified) {
  const std::string ue5 = shared_dir() + "/reference/fixtures/skills-ue5", lab = shared_dir() + "/reference/fixtures/skills-lab";
  if (!fs::is_directory(ue5) || !fs::is_directory(lab))
    GTEST_SKIP() << "../shared/reference/fixtures not present (fresh clone without shared/)";
  auto u = load_catalogue({ue5});
  ASSERT_EQ(u.size(), 12u);
  std::map<std::string, const Skill*> by_name;
  for (const auto& s : u) by_name[s.name] = &s;
  ASSERT_TRUE(by_name.count("task-rendezvous"));
  EXPECT_EQ(by_name["task-rendezvous"]->kind, SkillKind::Task);
  EXPECT_FALSE(by_name["task-rendezvous"]->routing_keywords.empty());
  EXPECT_EQ(by_name["core-foundation"]->kind, SkillKind::Core);
  EXPECT_EQ(by_name["mode-react"]->kind, SkillKind::None) << "mode skills have no kind";
  EXPECT_EQ(by_name["mode-react"]->run_mode_scope, std::vector<std::string>{"*"});
  EXPECT_FALSE(by_name["task-rendezvous"]->sections.empty());
  EXPECT_EQ(by_name["task-rendezvous"]->sections.front().first, "task goal");
  auto l = load_catalogue({lab});
  EXPECT_EQ(l.size(), 9u);
  auto both = load_catalogue({ue5, lab});
  EXPECT_LT(both.size(), u.size() + l.size()) << "the first occurrence of a name wins across roots";
}

void expect_error(const std::string& text, const std::string& where, const std::string& what, const std::string& dir = "my-skill") {
  try {
    parse_skill(text, "skills/my-skill/SKILL.md", dir);
    ADD_FAILURE() << "accepted: " << text;
  } catch (const SkillError& e) {
    EXPECT_NE(std::string(e.what()).find("skills/my-skill/SKILL.md:" + where + ": "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(SkillFile, ParsesFrontMatterMetadataLearnedFieldsAndSections) {
  Skill s = parse_skill(R"(---
name: my-skill
description: Hold 2 m in front of the target.
metadata:
  skill_kind: helper
  routing_summary: When the range is known.
  routing_keywords: [range, hold]
source: learned
version: 3
run_mode_scope: react
task_scope:
  - rendezvous-hold-front
---
# Intent
Keep the range.

# Rule
Step 20 % of the range.
)",
                        "x/SKILL.md", "my-skill");
  EXPECT_EQ(s.kind, SkillKind::Helper);
  EXPECT_EQ(s.routing_keywords, (std::vector<std::string>{"range", "hold"}));
  EXPECT_EQ(s.source, "learned");
  EXPECT_EQ(s.version, 3);
  EXPECT_EQ(s.run_mode_scope, std::vector<std::string>{"react"});
  EXPECT_EQ(s.task_scope, std::vector<std::string>{"rendezvous-hold-front"});
  ASSERT_EQ(s.sections.size(), 2u);
  EXPECT_EQ(s.sections[1].first, "rule");
  EXPECT_EQ(s.sections[1].second, "Step 20 % of the range.\n");
}

TEST(SkillFile, MalformedFilesNameTheFileAndLine) {
  expect_error("# no front matter\n", "1", "must start with a '---' line");
  expect_error("---\nname: my-skill\ndescription: x\n", "3", "not closed");
  expect_error("---\nname: my-skill\ndescription: [unclosed\n---\n", "4", "invalid YAML");
  expect_error("---\nname: other-skill\ndescription: x\n---\n", "2", "must equal its directory name 'my-skill'");
  expect_error("---\nname: My_Skill\ndescription: x\n---\n", "2", "lower-case letters", "My_Skill");
  expect_error("---\nname: my-skill\ndescription: " + std::string(1100, 'x') + "\n---\n", "3", "1-1024 characters");
  expect_error("---\nname: my-skill\ndescription: x\ncolour: red\n---\n", "4", "unknown front-matter field 'colour'");
  expect_error("---\nname: my-skill\ndescription: x\nmetadata:\n  skill_kind: wizard\n---\n", "5", "must be core, task or helper");
  expect_error("---\nname: my-skill\ndescription: x\nversion: two\n---\n", "4", "version must be an integer");
  expect_error("---\nname: my-skill\n---\n", "2", "missing required field 'description'");
}

TEST(SkillCatalogue, ADirectoryWithoutSkillMdIsAnError) {
  const fs::path root = fs::path(sm::test::write_temp_file("x", "")).parent_path() / "skills_root";
  fs::create_directories(root / "empty-skill");
  EXPECT_THROW(load_catalogue({root.string()}), SkillError);
}

}  // namespace

namespace {
TEST(SkillCatalogue, OurCatalogueLoadsAndRoutingCandidatesAreComplete) {
  auto cat = load_catalogue({sm::test::source_dir() + "/skills"});
  std::set<std::string> names;
  for (const auto& s : cat) {
    names.insert(s.name);
    if (s.kind == SkillKind::Task || s.kind == SkillKind::Helper) {
      EXPECT_FALSE(s.routing_summary.empty()) << s.name;
      EXPECT_FALSE(s.routing_keywords.empty()) << s.name;
    }
    if (s.name.rfind("mode-", 0) == 0) EXPECT_EQ(s.kind, SkillKind::None) << s.name;
  }
  for (const char* n :
       {"core-foundation", "task-rendezvous", "task-search-approach", "task-inspection", "task-fly-around", "distance-strategy",
        "target-recovery", "perception-strategy", "compute-strategy", "mode-react", "mode-prospective-planner", "mode-prospective-selector",
        "lab-task-approach-front", "lab-task-search-approach", "lab-task-inspection"})
    EXPECT_TRUE(names.count(n)) << n;
}
}  // namespace

#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"

namespace {

std::vector<Skill> our_catalogue() { return load_catalogue({sm::test::source_dir() + "/skills"}); }
std::vector<std::string> profile_names() { return sm::tools::ToolProfiles::load(sm::tools::default_tool_profiles_file(), {}).names(); }

TEST(ManifestTest, ShippedManifestValidatesAgainstOurSkillsAndProfiles) {
  auto cat = our_catalogue();
  Manifest m = load_manifest(default_manifest_file(), cat, profile_names());
  EXPECT_EQ(m.tasks.size(), 7u) << "the reference's four and the three lab tasks";
  EXPECT_EQ(m.tasks.at("inspection-diagnosis").fallback_skills.front(), "task-inspection");
  // the lab tasks route through the lab's own gateway, never the spacecraft skills
  for (const char* t : {"lab-rendezvous", "lab-search", "lab-inspection"}) {
    EXPECT_EQ(m.tasks.at(t).skill_gateway, "lab") << t;
    for (const auto& s : m.candidates_for(t)) EXPECT_EQ(s.rfind("lab-", 0), 0u) << t << " may route to " << s;
    EXPECT_EQ(m.tasks.at(t).default_tool_profile, "lab_nav_minimal") << t;
  }
  EXPECT_EQ(m.fallback_for("lab-search"), "lab-task-search-approach");
  EXPECT_EQ(m.candidates_for("rendezvous-hold-front"), m.candidates) << "the others keep the main gateway";
  EXPECT_EQ(m.modes.at("prospective").at("planner"), std::vector<std::string>{"mode-prospective-planner"});
  EXPECT_EQ(m.max_helper_skills, 2);
}

TEST(ManifestTest, EveryProblemIsReportedWithItsEntry) {
  auto cat = our_catalogue();
  const std::string bad = sm::test::write_temp_file("manifest.json", R"({
    "tasks": {"t": {"evaluation_profile": "x", "default_tool_profile": "warp", "user_task": "go",
                    "fallback_skills": ["distance-strategy", "no-such-skill"]}},
    "modes": {"react": {"main": ["mode-missing"]}},
    "free_task": {"default_tool_profile": "hybrid_nav"},
    "skill_gateway": {"always_on_skills": ["core-foundation", "task-rendezvous"],
                      "candidate_skills": ["task-rendezvous", "mode-react"], "fallback_skill": "task-rendezvous",
                      "max_helper_skills": -1}})");
  try {
    load_manifest(bad, cat, profile_names());
    FAIL() << "accepted";
  } catch (const ManifestError& e) {
    const std::string msg = e.what();
    for (const char* want : {"tasks.t.fallback_skills: skill 'no-such-skill' is not in the catalogue",
                             "tasks.t: the first fallback skill 'distance-strategy' must be a task skill",
                             "tasks.t.default_tool_profile: tool profile 'warp' does not exist",
                             "modes.react.main: skill 'mode-missing' is not in the catalogue", "'task-rendezvous' must be a core skill",
                             "'task-rendezvous' is both always on and a candidate", "'mode-react' must be a task or helper skill",
                             "max_helper_skills must be a non-negative integer"})
      EXPECT_NE(msg.find(want), std::string::npos) << want << "\n" << msg;
  }
}

TEST(PromptAssembly, OrderDedupDelimitersAndByteStability) {
  auto cat = our_catalogue();
  Manifest m = load_manifest(default_manifest_file(), cat, profile_names());
  auto skills = prompt_skills(m, cat, "react", "main", {"task-rendezvous", "distance-strategy", "core-foundation"}, {});
  std::vector<std::string> names;
  for (const Skill* s : skills) names.push_back(s->name);
  EXPECT_EQ(names, (std::vector<std::string>{"core-foundation", "task-rendezvous", "distance-strategy", "mode-react"}));
  const std::string a = assemble_system_prompt(skills), b = assemble_system_prompt(skills);
  EXPECT_EQ(a, b) << "byte-identical for the same inputs";
  EXPECT_NE(a.find("Activated skills: core-foundation, task-rendezvous, distance-strategy, mode-react"), std::string::npos);
  EXPECT_LT(a.find("===== BEGIN SKILL core-foundation ====="), a.find("===== BEGIN SKILL task-rendezvous ====="));
  EXPECT_NE(a.find("===== END SKILL mode-react ====="), std::string::npos);
  EXPECT_NE(a.find("dyaw > 0"), std::string::npos) << "the body is included";
  auto planner = prompt_skills(m, cat, "prospective", "planner", {"task-rendezvous"}, {});
  EXPECT_EQ(planner.back()->name, "mode-prospective-planner");
}

TEST(PromptAssembly, LearnedSkillsAreShownCompactlyAfterTheModeSkills) {
  auto cat = our_catalogue();
  Manifest m = load_manifest(default_manifest_file(), cat, profile_names());
  const std::string text =
      "---\nname: rendezvous-standard-lesson\ndescription: Close faster when far.\nsource: learned\n"
      "status: active\nversion: 2\nparent_skill: task-rendezvous\ntrigger_condition: range above 6 m\n"
      "task_scope: [rendezvous-hold-front]\nrun_mode_scope: [standard]\n---\n"
      "# Intent\nReach the band in fewer steps.\n\n# Trigger\nRange above 6 m and the target centred.\n\n"
      "# Rule\nTranslate 80% of the remaining range.\n\n# Constraints\nNever inside 3 m.\n\n"
      "# Evidence\nEpisode e-17 timed out after 50 steps.\n";
  Skill learned = parse_skill(text, "learned/rendezvous-standard-lesson/SKILL.md", "rendezvous-standard-lesson");
  auto skills = prompt_skills(m, cat, "react", "main", {"task-rendezvous"}, {&learned});
  ASSERT_EQ(skills.back()->name, "rendezvous-standard-lesson") << "learned skills come last";
  EXPECT_EQ(skills[skills.size() - 2]->name, "mode-react");
  const std::string p = assemble_system_prompt(skills);
  const std::string block = p.substr(p.find("===== BEGIN SKILL rendezvous-standard-lesson ====="));
  EXPECT_NE(block.find("Source: learned\nParent Skill: task-rendezvous\nTrigger Condition: range above 6 m"), std::string::npos) << block;
  EXPECT_NE(block.find("Intent:\nReach the band in fewer steps.\n\nTrigger:\nRange above 6 m and the target centred.\n\n"
                       "Rule:\nTranslate 80% of the remaining range.\n\nConstraints:\nNever inside 3 m."),
            std::string::npos)
      << block;
  EXPECT_EQ(block.find("e-17"), std::string::npos) << "the evidence stays out of the prompt";
  EXPECT_EQ(block.find("# Rule"), std::string::npos) << "compact form, not the body";
}

}  // namespace
