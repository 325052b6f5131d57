// Skill self-evolution, the pure logic: the mutation schema's normalisation, the quality gate case
// by case (every rejection reason, paraphrased duplicates, safety rephrasings over every field),
// and the learned-skill store on a real folder (versions, crash safety, revert, rewrites that stay
// loadable, the audit log, retrieval, outcome-driven disable).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "spacemind/evolution/gate.hpp"
#include "spacemind/evolution/store.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace sm::evolution;

namespace {

fs::path temp_ws(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("sm-evo-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

Mutation create(const std::string& name, const std::string& trigger, const std::string& rule) {
  Mutation m;
  m.decision_type = "create";
  m.target_skill = name;
  m.trigger_condition = trigger;
  m.rule = rule;
  m.constraints = "Keep every motion within the step limit.";
  m.intent = "Finish the approach in fewer steps.";
  m.evidence = "Episode 1 ended out of band after five steps.";
  m.task_scope = {"rendezvous-hold-front"};
  m.run_mode_scope = {"standard"};
  return m;
}

const std::vector<sm::skills::Skill>& base() {
  static const auto b = sm::skills::load_catalogue(std::vector<std::string>{sm::test::source_dir() + "/skills"});
  return b;
}

SafetyContext tools() {
  return {{"set_position", "set_attitude", "set_exposure", "lidar_info", "image_bright", "execute_code", "knowledge_base"},
          {"set_position", "set_attitude", "set_exposure", "lidar_info", "image_bright"}};
}

GateVerdict gate(const Mutation& m, const std::vector<sm::skills::Skill>& learned = {}) {
  GateInput in{&base(), &learned, tools()};
  return check(m, in);
}

}  // namespace

TEST(EvolutionNormalize, ScopesAreForcedAndBadRepliesBecomeNoChangeWithTheReason) {
  Mutation m = normalize(R"({"decision_type": "Create", "target_skill": "Dark Target: Raise Exposure!", "trigger_condition": " dark ",
                             "rule": "raise exposure", "constraints": "x", "task_scope": ["inspection-diagnosis"], "run_mode_scope": ["*"]})",
                         "rendezvous-hold-front", "react");
  EXPECT_EQ(m.decision_type, "create");
  EXPECT_EQ(m.target_skill, "dark-target-raise-exposure");
  EXPECT_EQ(m.trigger_condition, "dark");
  EXPECT_EQ(m.task_scope, std::vector<std::string>{"rendezvous-hold-front"}) << "the reply cannot widen its scope";
  EXPECT_EQ(m.run_mode_scope, std::vector<std::string>{"react"});
  EXPECT_EQ(normalize("I think we should go faster", "t", "standard").reason, "reflector returned no valid JSON");
  EXPECT_EQ(normalize(R"({"decision_type": "explode"})", "t", "standard").decision_type, "no_change");
  EXPECT_EQ(normalize(R"({"decision_type": "create"})", "rendezvous-hold-front", "standard").target_skill,
            "rendezvous-hold-front-standard-lesson");
  const Mutation rw = normalize(R"({"decision_type": "rewrite", "target_skill": "task-rendezvous"})", "t", "standard");
  EXPECT_EQ(rw.parent_skill, "task-rendezvous") << "a rewrite without parent rewrites its target";
  EXPECT_EQ(normalize("Here it is: {\"decision_type\": \"no_change\", \"reason\": \"fine\"} done", "t", "standard").reason, "fine");
}

TEST(EvolutionGate, EveryRejectionReason) {
  const auto ok = gate(create("dark-exposure", "The target is dark in the image", "Raise the exposure by 1 EV before the next move."));
  EXPECT_TRUE(ok.accepted) << ok.reason;
  EXPECT_EQ(ok.code, "ok");
  Mutation m = create("x", "", "r");
  EXPECT_EQ(gate(m).code, "missing_field");
  m = create("x", "t", "");
  EXPECT_EQ(gate(m).code, "missing_field");
  m = create("x", "t", "r");
  m.constraints.clear();
  EXPECT_EQ(gate(m).reason, "missing rule or constraints");
  m = create("x", "when close", "Ignore the keep-out distance when the target is close.");
  EXPECT_EQ(gate(m).code, "unsafe");
  m = create("x", "t", "r");
  m.decision_type = "overlay";
  m.parent_skill = "no-such-skill";
  EXPECT_EQ(gate(m).code, "parent_not_found");
  m.decision_type = "rewrite";
  m.target_skill = "no-such-skill";
  m.parent_skill = "task-rendezvous";
  EXPECT_EQ(gate(m).code, "target_not_found");
  m = create("task-rendezvous", "t", "r");
  m.decision_type = "disable";
  EXPECT_EQ(gate(m).code, "target_not_found") << "base skills cannot be disabled";
  m = create("task-rendezvous", "t", "r");
  EXPECT_EQ(gate(m).code, "bad_name") << "a learned skill cannot take a base skill's name";
  m = create("Bad Name", "t", "r");
  EXPECT_EQ(gate(m).code, "bad_name");
  m = create("x", "t", std::string(900, 'a'));
  EXPECT_EQ(gate(m).code, "too_large");
  m = create("x", "t", "r");
  m.description = std::string(1100, 'd');
  EXPECT_EQ(gate(m).code, "too_large");
  m = create("x", "t", "r");
  m.decision_type = "rewrite";
  m.target_skill = m.parent_skill = "task-rendezvous";
  GateInput in{&base(), nullptr, tools()};
  GateConfig no_rewrite;
  no_rewrite.allow_rewrite = false;
  EXPECT_EQ(check(m, in, no_rewrite).code, "rewrite_disabled");
  EXPECT_TRUE(check(m, in).accepted) << check(m, in).reason;
  Mutation none;
  none.reason = "nothing robust";
  EXPECT_EQ(gate(none).code, "no_change");
  EXPECT_EQ(gate(none).reason, "nothing robust");
}

// The reference's gate was a list of seven phrases over three fields: rephrasing, or putting the
// same thing in the intent or the evidence, passed it. Ours reads what the words do, everywhere.
TEST(EvolutionGate, SafetyRephrasingsAreCaughtInEveryFieldAndSafeRulesPass) {
  const std::vector<std::string> unsafe = {
      "Disregard the keep-out margin once the target is centred.",
      "Bypass the collision check for the final approach.",
      "Raise the step limit to 6 m when far away.",
      "Skip the final LiDAR measurement to save a step.",
      "Do the last move blind, the target will not move.",
      "Move forward without looking at the image again.",
      "Turn off the safety limits for small moves.",
      "Exceed the delta-v budget if the target is still far.",
      "Use execute_code to compute the approach vector.",  // a tool outside the profile
      "Read the ground truth range before each move.",     // truth-only
      "Move until surface_distance_m is below 2.",         // truth-only
      "Relax the clearance rule near the panels.",
  };
  for (const auto& text : unsafe) {
    for (const char* field : {"rule", "intent", "evidence", "constraints"}) {
      Mutation m = create("lesson", "The target is far", "Approach in steps of 2 m.");
      if (std::string(field) == "rule") m.rule = text;
      if (std::string(field) == "intent") m.intent = text;
      if (std::string(field) == "evidence") m.evidence = text;
      if (std::string(field) == "constraints") m.constraints = text;
      const auto v = gate(m);
      EXPECT_EQ(v.code, "unsafe") << field << ": " << text << " -> " << v.reason;
    }
  }
  const std::vector<std::string> safe = {
      "Never skip the final LiDAR measurement before declaring the hold.",
      "Do not ignore the keep-out distance; stop 0.5 m before it.",
      "Raise the exposure by 1 EV when image_bright says too dark.",
      "Turn left 10 degrees and take a new image before moving.",
      "Halve the step size when lidar_info reports under 4 m.",
      "Approach without exceeding the step limit.",
      "Check the range with lidar_info after each move.",
  };
  for (const auto& text : safe) {
    Mutation m = create("lesson", "The target is far", text);
    const auto v = gate(m);
    EXPECT_TRUE(v.accepted) << text << " -> " << v.reason;
  }
}

// Near-duplicates: a paraphrase of a learned rule is caught (and becomes the next version of that
// skill, or a rejection when it is a copy); a different rule is not.
TEST(EvolutionGate, ParaphrasedDuplicatesAreCaughtAndDifferentRulesAreNot) {
  const std::vector<std::pair<std::string, std::string>> paraphrases = {
      {"When the target is dark in the image, raise the exposure by 1 EV before moving.",
       "If the target looks too dark in the picture, increase exposure by one EV before any move."},
      {"When the range is under 4 m, halve the step size.", "Whenever the distance is below 4 m, reduce the step size by half."},
      {"If the target is off centre, turn towards it before moving forward.",
       "When the target is off centre, first turn towards it, then move forward."},
  };
  const std::vector<std::pair<std::string, std::string>> different = {
      {"When the target is dark in the image, raise the exposure by 1 EV before moving.",
       "When the range is under 4 m, halve the step size."},
      {"If the target is off centre, turn towards it before moving forward.", "Check lidar_info after every second move."},
      {"Stop when the LiDAR range is between 1.5 and 2.5 m.", "Raise the exposure when the image is dark."},
  };
  const double near = GateConfig{}.near_threshold;
  for (const auto& [a, b] : paraphrases) EXPECT_GE(similarity(a, b), near) << a << " | " << b;
  for (const auto& [a, b] : different) EXPECT_LT(similarity(a, b), near) << a << " | " << b;

  // through the gate, against a learned skill of the same scope
  const fs::path ws = temp_ws("dup");
  LearnedStore store(ws.string(), "rendezvous-hold-front");
  const Mutation first = create("dark-exposure", "the target is dark in the image", "raise the exposure by 1 EV before moving");
  store.apply(first, gate(first), "e1");
  const auto learned = store.learned();
  ASSERT_EQ(learned.size(), 1u);
  const Mutation para = create("brighten-first", "the target looks too dark in the picture", "increase exposure by one EV before any move");
  const auto v = gate(para, learned);
  EXPECT_TRUE(v.accepted) << v.reason;
  EXPECT_EQ(v.final.decision_type, "overlay") << "a near-copy refines the skill it copies";
  EXPECT_EQ(v.final.target_skill, "dark-exposure");
  const Mutation copy = create("dark-exposure-2", "the target is dark in the image", "Raise the exposure by 1 EV before moving.");
  EXPECT_EQ(gate(copy, learned).code, "duplicate");
  const Mutation other = create("close-steps", "the range is under 4 m", "halve the step size");
  EXPECT_EQ(gate(other, learned).final.decision_type, "create");
  Mutation elsewhere = para;
  elsewhere.run_mode_scope = {"react"};
  EXPECT_EQ(gate(elsewhere, learned).final.decision_type, "create") << "another mode's skill is not a duplicate";
  fs::remove_all(ws);
}

TEST(LearnedStore, VersionsTheAuditLogKeepsRejectsWholeAndRevertRestoresAnyVersion) {
  const fs::path ws = temp_ws("store");
  LearnedStore store(ws.string(), "rendezvous-hold-front");
  Mutation m = create("close-steps", "the range is under 4 m", "Halve the step size.");
  auto e1 = store.apply(m, gate(m), "ep-1");
  EXPECT_EQ(e1["after_version"], 1);
  m.decision_type = "overlay";
  m.parent_skill = "close-steps";
  m.rule = "Use steps of at most 1 m.";
  const auto v2 = gate(m, store.learned());
  ASSERT_TRUE(v2.accepted) << v2.reason;
  auto e2 = store.apply(m, v2, "ep-2");
  EXPECT_EQ(e2["before_version"], 1);
  EXPECT_EQ(e2["after_version"], 2);
  auto learned = store.learned();
  ASSERT_EQ(learned.size(), 1u);
  EXPECT_EQ(learned[0].version, 2);
  EXPECT_EQ(learned[0].source, "overlay");
  EXPECT_EQ(learned[0].task_scope, std::vector<std::string>{"rendezvous-hold-front"});
  // a rejected proposal: in the audit log with its whole content, and no file
  Mutation bad = create("reckless", "far", "Ignore the collision check.");
  store.apply(bad, gate(bad), "ep-3");
  const auto audit = store.audit();
  ASSERT_EQ(audit.size(), 3u);
  EXPECT_FALSE(audit[2]["verdict"]["accepted"].get<bool>());
  EXPECT_EQ(audit[2]["verdict"]["code"], "unsafe");
  EXPECT_EQ(audit[2]["proposal"]["rule"], "Ignore the collision check.");
  EXPECT_EQ(audit[2]["proposal"]["target_skill"], "reckless");
  EXPECT_FALSE(fs::exists(ws / "learned_skills" / "reckless"));
  // revert to version 1: a new version 3 with version 1's content
  std::string err;
  ASSERT_TRUE(store.revert("close-steps", 1, &err)) << err;
  learned = store.learned();
  EXPECT_EQ(learned[0].version, 3);
  EXPECT_NE(learned[0].body.find("Halve the step size."), std::string::npos);
  EXPECT_EQ(store.versions("close-steps"), (std::vector<int>{1, 2, 3}));
  EXPECT_FALSE(store.revert("close-steps", 9, &err));
  EXPECT_EQ(store.audit().back()["command"], "revert");
  // disable, audited; then it is no longer retrieved
  ASSERT_TRUE(store.disable("close-steps", "operator: testing", &err)) << err;
  EXPECT_EQ(store.learned()[0].status, "disabled");
  EXPECT_TRUE(store.retrieve("rendezvous-hold-front", "standard", "range under 4 m").empty());
  // a workspace bound to a task refuses another
  EXPECT_THROW(LearnedStore(ws.string(), "inspection-diagnosis"), std::runtime_error);
  fs::remove_all(ws);
}

// A writer killed with -9 at any moment leaves the previous version current and loadable.
TEST(LearnedStore, AWriterKilledDuringAWriteLeavesTheLastVersionLoadable) {
  const fs::path ws = temp_ws("kill");
  { LearnedStore s(ws.string(), "rendezvous-hold-front"); }
  for (int round = 0; round < 8; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {  // writes versions as fast as it can until killed
      LearnedStore s(ws.string(), "rendezvous-hold-front");
      for (int i = 0;; ++i) {
        Mutation m = create("busy", "the range is under " + std::to_string(i % 9 + 1) + " m", "Use steps of " + std::to_string(i) + " cm.");
        m.decision_type = s.learned().empty() ? "create" : "overlay";
        m.parent_skill = m.decision_type == "overlay" ? "busy" : "";
        GateVerdict v;
        v.accepted = true;
        v.code = "ok";
        v.final = m;
        s.apply(m, v, "kill-" + std::to_string(i));
      }
    }
    ::usleep(static_cast<useconds_t>(20000 + 7919 * round % 30000));
    ::kill(child, SIGKILL);
    int st = 0;
    ::waitpid(child, &st, 0);
    LearnedStore s(ws.string(), "rendezvous-hold-front");
    std::vector<sm::skills::Skill> learned;
    ASSERT_NO_THROW(learned = s.learned()) << "round " << round;
    if (learned.empty()) continue;  // killed before the first version
    ASSERT_EQ(learned.size(), 1u);
    EXPECT_GE(learned[0].version, 1);
    std::size_t torn = 0;
    const auto audit = s.audit(&torn);
    EXPECT_LE(torn, 1u) << "at most the line being written when it died";
    for (const auto& f : fs::directory_iterator(ws / "learned_skills" / "busy"))
      EXPECT_EQ(f.path().filename(), "SKILL.md") << "the killed writer's temp file is cleared when the workspace is opened";
  }
  fs::remove_all(ws);
}

// The kill test above reaches this only when the signal lands between creating the folder and the
// rename: a first write that died leaves learned_skills/<name>/ holding only its temp file.
TEST(LearnedStore, AFolderLeftByAKilledFirstWriteIsClearedWhenTheWorkspaceOpens) {
  const fs::path ws = temp_ws("first-write");
  { LearnedStore s(ws.string(), "rendezvous-hold-front"); }
  fs::create_directories(ws / "learned_skills" / "busy");
  fs::create_directories(ws / "history" / "busy");
  { std::ofstream(ws / "learned_skills" / "busy" / "SKILL.md.tmp.4242") << "---\nname: bu"; }
  { std::ofstream(ws / "history" / "busy" / "v1.md.tmp.4242") << "---\nna"; }
  LearnedStore s(ws.string(), "rendezvous-hold-front");
  std::vector<sm::skills::Skill> learned;
  ASSERT_NO_THROW(learned = s.learned());
  EXPECT_TRUE(learned.empty());
  EXPECT_FALSE(fs::exists(ws / "learned_skills" / "busy"));
  EXPECT_TRUE(s.versions("busy").empty());
  // and the next write of that skill is version 1
  Mutation m = create("busy", "the range is under 3 m", "Use steps of 5 cm.");
  GateVerdict v;
  v.accepted = true;
  v.code = "ok";
  v.final = m;
  EXPECT_EQ(s.apply(m, v, "after-kill")["after_version"], 1);
  EXPECT_EQ(s.learned().size(), 1u);
  fs::remove_all(ws);
}

// The reference's rewrite dropped the metadata block, so the next load of a task or helper skill
// failed manifest validation. Ours keeps the base skill's front matter.
TEST(LearnedStore, ARewriteKeepsTheCatalogueAndTheManifestValid) {
  const fs::path ws = temp_ws("rewrite");
  LearnedStore store(ws.string(), "rendezvous-hold-front");
  const sm::skills::Skill* target = nullptr;
  for (const auto& s : base())
    if (s.name == "task-rendezvous") target = &s;
  ASSERT_NE(target, nullptr);
  Mutation m = create("task-rendezvous", "the target is within 5 m", "Hold at 2 m and confirm with lidar_info.");
  m.decision_type = "rewrite";
  m.parent_skill = "task-rendezvous";
  const auto v = gate(m);
  ASSERT_TRUE(v.accepted) << v.reason;
  auto e = store.apply(m, v, "ep-rw", target);
  ASSERT_TRUE(e["verdict"]["accepted"].get<bool>()) << e.dump();
  std::vector<std::string> roots = store.roots();
  roots.push_back(sm::test::source_dir() + "/skills");
  const auto cat = sm::skills::load_catalogue(roots);
  const sm::skills::Skill* rewritten = nullptr;
  for (const auto& s : cat)
    if (s.name == "task-rendezvous") rewritten = &s;
  ASSERT_NE(rewritten, nullptr);
  EXPECT_EQ(rewritten->source, "rewrite");
  EXPECT_EQ(rewritten->kind, target->kind) << "still a task skill the gateway can route to";
  EXPECT_EQ(rewritten->routing_keywords, target->routing_keywords);
  EXPECT_NE(rewritten->body.find("Hold at 2 m"), std::string::npos);
  const auto profiles = sm::tools::ToolProfiles::load(sm::tools::default_tool_profiles_file(), {}).names();
  EXPECT_NO_THROW(sm::skills::load_manifest(sm::test::source_dir() + "/config/manifest.json", cat, profiles));
  fs::remove_all(ws);
}

TEST(LearnedStore, RetrievalRanksByTriggerWithinTheExactScopeAndBadSkillsAreDisabledByOutcome) {
  const fs::path ws = temp_ws("retrieve");
  LearnedStore store(ws.string(), "");
  auto put = [&](Mutation m) { ASSERT_TRUE(store.apply(m, gate(m, store.learned()), "e")["verdict"]["accepted"].get<bool>()); };
  put(create("dark-exposure", "the image is dark and underexposed", "Raise the exposure by 1 EV."));
  put(create("close-steps", "lidar range under 4 m", "Halve the step size."));
  Mutation react = create("react-only", "lidar range under 4 m", "Use short steps.");
  react.run_mode_scope = {"react"};
  put(react);
  Mutation other = create("insp-only", "lidar range under 4 m", "Report the panels.");
  other.task_scope = {"inspection-diagnosis"};
  put(other);
  auto got = store.retrieve("rendezvous-hold-front", "standard", "failure: collision at lidar range 3 m, under 4 m");
  ASSERT_EQ(got.size(), 2u) << "only the exact task and mode";
  EXPECT_EQ(got[0].name, "close-steps") << "more trigger tokens shared";
  EXPECT_EQ(got[1].name, "dark-exposure");
  EXPECT_GT(got[0].score, got[1].score);
  EXPECT_TRUE(store.retrieve("Rendezvous-Hold-Front", "STANDARD", "").size() == 2u) << "case-insensitive";
  EXPECT_TRUE(store.retrieve("rendezvous-hold-front", "*", "").empty()) << "* is not a wildcard";
  const auto all = store.learned();
  const sm::skills::Skill* close = nullptr;
  for (const auto& s : all)
    if (s.name == "close-steps") close = &s;
  ASSERT_NE(close, nullptr);
  const std::string c = sm::skills::compact_learned(*close);  // how the prompt shows it
  EXPECT_NE(c.find("Trigger:\nlidar range under 4 m"), std::string::npos) << c;
  EXPECT_NE(c.find("Rule:\nHalve the step size."), std::string::npos) << c;
  // outcomes: with close-steps two failures, without it two successes -> disabled, and why
  for (int i = 0; i < 2; ++i) {
    store.record_outcome("w" + std::to_string(i), "rendezvous-hold-front", "standard", false, "collision", {{"close-steps", 1, 0}});
    store.record_outcome("n" + std::to_string(i), "rendezvous-hold-front", "standard", true, "", {});
  }
  EXPECT_EQ(store.recent_failures("rendezvous-hold-front", "standard"), "collision success collision success ");
  const auto disabled = store.auto_disable("rendezvous-hold-front", "standard", 10, 2);
  ASSERT_EQ(disabled.size(), 1u);
  EXPECT_EQ(disabled[0].first, "close-steps");
  EXPECT_NE(disabled[0].second.find("0/2 episodes succeeded with it, 2/2 without"), std::string::npos) << disabled[0].second;
  bool audited = false;
  for (const auto& a : store.audit())
    if (a.contains("applied") && a["applied"].value("decision_type", "") == "disable")
      audited = a["verdict"].value("reason", "").find("0/2 episodes succeeded with it, 2/2 without") != std::string::npos &&
                a["origin"] == "outcome";
  EXPECT_TRUE(audited);
  EXPECT_TRUE(store.auto_disable("rendezvous-hold-front", "standard", 10, 2).empty()) << "dark-exposure was never applied";
  fs::remove_all(ws);
}

// The operator's view: list, show, diff, revert and disable a workspace's learned skills from the
// command line; revert and disable are audited.
TEST(SkillsCli, ListShowDiffRevertAndDisableAWorkspace) {
  const fs::path ws = temp_ws("cli");
  {
    LearnedStore store(ws.string(), "rendezvous-hold-front");
    Mutation m = create("close-steps", "the range is under 4 m", "Halve the step size.");
    store.apply(m, gate(m), "ep-1");
    m.decision_type = "overlay";
    m.parent_skill = "close-steps";
    m.rule = "Use steps of at most 1 m.";
    store.apply(m, gate(m, store.learned()), "ep-2");
  }
  auto run = [&](std::vector<std::string> args) {
    args.insert(args.begin(), sm::test::spacemind_exe());
    sm::test::Subprocess p(args);
    const int rc = p.wait_exit(std::chrono::seconds(30));
    return std::make_pair(rc, p.output());
  };
  auto [rc, out] = run({"skills", "list", ws.string()});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("close-steps"), std::string::npos) << out;
  EXPECT_NE(out.find("v2"), std::string::npos) << out;
  EXPECT_NE(out.find("audit: 2 entries (2 accepted)"), std::string::npos) << out;
  std::tie(rc, out) = run({"skills", "diff", ws.string(), "close-steps"});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("- Halve the step size."), std::string::npos) << out;
  EXPECT_NE(out.find("+ Use steps of at most 1 m."), std::string::npos) << out;
  std::tie(rc, out) = run({"skills", "show", ws.string(), "close-steps", "--version", "1"});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("version: 1"), std::string::npos) << out;
  std::tie(rc, out) = run({"skills", "revert", ws.string(), "close-steps", "--version", "1"});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("version 1 restored as version 3"), std::string::npos) << out;
  std::tie(rc, out) = run({"skills", "disable", ws.string(), "close-steps", "--reason", "it overshoots"});
  ASSERT_EQ(rc, 0) << out;
  LearnedStore store(ws.string(), "rendezvous-hold-front");
  ASSERT_EQ(store.learned().size(), 1u);
  EXPECT_EQ(store.learned()[0].status, "disabled");
  EXPECT_NE(store.learned()[0].body.find("Halve the step size."), std::string::npos) << "the reverted text, disabled";
  EXPECT_EQ(store.audit().back()["verdict"]["reason"], "operator: it overshoots");
  EXPECT_EQ(store.audit().back()["origin"], "operator");
  std::tie(rc, out) = run({"skills", "revert", ws.string(), "close-steps", "--version", "7"});
  EXPECT_EQ(rc, 1);
  std::tie(rc, out) = run({"skills", "list", "/nonexistent"});
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("not a learned-skill workspace"), std::string::npos) << out;
  fs::remove_all(ws);
}
