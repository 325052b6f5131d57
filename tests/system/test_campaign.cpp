// Campaigns: the file format and its expansion, the results database under parallel writers, the
// domain allocator, and whole campaigns with the stand-in (a rule-based pilot, not a VLM): the
// smoke campaign and its report against the database, a runner killed with -9 and resumed, and two
// campaigns at once on one machine.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "spacemind/campaign/campaign.hpp"
#include "spacemind/campaign/report.hpp"
#include "spacemind/campaign/results.hpp"
#include "spacemind/domain/domain_lease.hpp"
#include "support/netns.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;
namespace cp = sm::campaign;

namespace {

std::vector<std::string> episode_args() {  // every <arg> of the shipped episode deployment
  std::ifstream in(sm::test::source_dir() + "/deployment/episode.xml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  std::vector<std::string> out;
  std::regex re("<arg name=\"([a-z_]+)\"");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it) out.push_back((*it)[1]);
  return out;
}

cp::Known known() {
  auto k = cp::Known::shipped();
  k.args = episode_args();
  return k;
}

// rows as the official reader sees them
std::vector<std::map<std::string, std::string>> query(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  std::vector<std::map<std::string, std::string>> out;
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  while (s && sqlite3_step(s) == SQLITE_ROW) {
    std::map<std::string, std::string> row;
    for (int i = 0; i < sqlite3_column_count(s); ++i) {
      auto t = sqlite3_column_text(s, i);
      row[sqlite3_column_name(s, i)] = t ? reinterpret_cast<const char*>(t) : "NULL";
    }
    out.push_back(row);
  }
  sqlite3_finalize(s);
  sqlite3_close(h);
  return out;
}

std::vector<std::vector<std::string>> read_csv(const fs::path& f) {
  std::ifstream in(f);
  std::vector<std::vector<std::string>> out;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::string cur;
    bool q = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (q && c == '"' && i + 1 < line.size() && line[i + 1] == '"')
        cur += '"', ++i;
      else if (c == '"')
        q = !q;
      else if (c == ',' && !q)
        cells.push_back(cur), cur.clear();
      else
        cur += c;
    }
    cells.push_back(cur);
    out.push_back(cells);
  }
  return out;
}

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::path(sm::test::write_temp_file(name + ".keep", "")).parent_path() / name;
  fs::create_directories(d);
  return d;
}

json read_json(const fs::path& f) {
  std::ifstream in(f);
  return json::parse(in, nullptr, false);
}

// every episode folder holds only its own episode: the summary and each step name it, the
// summary's target is the one the database asked for, and the final position the referee used is
// the last one the episode's own simulator executed
void expect_isolated(const fs::path& db, const std::string& campaign) {
  for (const auto& r : query(db, "SELECT key, folder, satellite, args FROM episodes WHERE state='done'")) {
    const fs::path dir = r.at("folder");
    const json s = read_json(dir / "summary.json");
    ASSERT_TRUE(s.is_object()) << dir;
    EXPECT_EQ(s.value("episode_id", ""), campaign + "." + r.at("key"));
    EXPECT_EQ(s.value("satellite", ""), json::parse(r.at("args")).value("satellite", "CAPSTONE"));
    std::ifstream st(dir / "steps.jsonl");
    int n = 0;
    for (std::string line; std::getline(st, line); ++n)
      EXPECT_EQ(json::parse(line).value("episode_id", ""), campaign + "." + r.at("key")) << dir;
    EXPECT_GT(n, 0) << dir;
    std::ifstream tr(dir / "sim-truth.jsonl");
    json last;
    for (std::string line; std::getline(tr, line);) {
      auto j = json::parse(line, nullptr, false);
      if (j.is_object() && j.contains("position")) last = j;
    }
    ASSERT_TRUE(s.contains("final_servicer_position_m")) << dir;
    if (last.is_null()) continue;  // nothing moved (an inspection from where it started)
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(s["final_servicer_position_m"][i].get<double>(), last["position"][i].get<double>(), 0.01) << dir;
  }
}

}  // namespace

TEST(CampaignFile, ExpandsTheMatrixGroupsOverridesRoundsAndSeeds) {
  const auto f = sm::test::write_temp_file("c1.yaml", R"(
name: t
layout: reasoning
args: {tool_profile: hybrid_nav}
matrix: {mode: [standard, react], condition: [C1, C2]}
repetitions: 2
seed: 7
overrides:
  - match: {mode: react, condition: C2}
    args: {max_steps: 20}
groups:
  - {name: budget, args: {condition: C2, delta_v_budget: e2}, matrix: {task: [rendezvous-hold-front]}}
  - {name: chain, rounds: 3, matrix: {satellite: [IBEX]}}
)");
  std::string err;
  auto c = cp::load(f, known(), &err);
  ASSERT_TRUE(c) << err;
  // main: 2 x 2 x 2 reps; budget: 1 x 2 reps; chain: 3 rounds x 2 reps
  ASSERT_EQ(c->episodes.size(), 8u + 2u + 6u);
  EXPECT_EQ(c->episodes[0].key, "standard-C1-rep1");
  EXPECT_EQ(c->episodes[0].args.at("tool_profile"), "hybrid_nav");
  std::set<std::string> keys;
  std::set<std::uint64_t> seeds;
  for (const auto& e : c->episodes) {
    keys.insert(e.key);
    seeds.insert(e.seed);
    EXPECT_EQ(e.args.at("seed"), std::to_string(e.seed));
    const bool overridden = e.group == "main" && e.args.at("mode") == "react" && e.args.at("condition") == "C2";
    EXPECT_EQ(e.args.count("max_steps") == 1, overridden) << e.key;
  }
  EXPECT_EQ(keys.size(), c->episodes.size());
  EXPECT_EQ(seeds.size(), c->episodes.size());
  // the reference's E2 preset: 1.5 x (|(-15,2,-1)| - 2 m) = 19.7 m at the C2 rendezvous pose
  EXPECT_EQ(c->episodes[8].key, "budget-rendezvous-hold-front-rep1");
  EXPECT_EQ(c->episodes[8].args.at("delta_v_budget"), "19.7");
  EXPECT_EQ(c->episodes[10].key, "chain-IBEX-round1-rep1");
  EXPECT_EQ(c->episodes[15].round, 3);
  // the same file gives the same seeds
  auto again = cp::load(f, known(), &err);
  ASSERT_TRUE(again);
  for (std::size_t i = 0; i < c->episodes.size(); ++i) EXPECT_EQ(again->episodes[i].seed, c->episodes[i].seed);
}

TEST(CampaignFile, RefusesUnknownKeysArgsAndValuesNamingEach) {
  const auto f = sm::test::write_temp_file("bad.yaml", R"(
name: bad
matirx: {mode: [standard]}
args: {satelite: CAPSTONE}
matrix: {satellite: [Capstone, IBEX, IBEX], mode: [fast], stress: ["E1,E9"]}
)");
  std::string err;
  EXPECT_FALSE(cp::load(f, known(), &err));
  EXPECT_NE(err.find("unknown key 'matirx' (did you mean 'matrix'?)"), std::string::npos) << err;
  EXPECT_NE(err.find("'satelite' is not an arg of the deployment (did you mean 'satellite'?)"), std::string::npos) << err;
  EXPECT_NE(
      err.find(
          "unknown satellite 'Capstone' (known: CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens, Artemis); did you mean 'CAPSTONE'?"),
      std::string::npos)
      << err;
  EXPECT_NE(err.find("lists 'IBEX' twice"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown mode 'fast'"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown stress preset 'E9'"), std::string::npos) << err;
  EXPECT_NE(err.find("bad.yaml:3"), std::string::npos) << "errors name the line: " << err;
}

TEST(ShippedCampaigns, HaveThePapersEpisodeCountsAndSetOnlyDeploymentArgs) {
  const std::map<std::string, std::size_t> expected = {
      {"smoke", 4},      {"paper-tools", 9}, {"paper-reasoning", 135},   {"paper-evolution", 30},
      {"paper-lab", 18}, {"stress", 171},    {"paper-lab-emulator", 18}, {"soak", 200}};
  for (const auto& [name, n] : expected) {
    std::string err;
    auto c = cp::load(sm::test::source_dir() + "/campaigns/" + name + ".yaml", known(), &err);
    ASSERT_TRUE(c) << name << ": " << err;
    EXPECT_EQ(c->episodes.size(), n) << name;
  }
  std::string err;
  auto stress = cp::load(sm::test::source_dir() + "/campaigns/stress.yaml", known(), &err);
  ASSERT_TRUE(stress);
  std::map<std::string, std::string> budget;
  for (const auto& e : stress->episodes)
    if (e.args.count("delta_v_budget")) budget[e.group + "/" + e.args.at("task")] = e.args.at("delta_v_budget");
  EXPECT_EQ(budget["E2/rendezvous-hold-front"], "19.7");
  EXPECT_EQ(budget["E2/search-then-approach"], "19.7");
  EXPECT_EQ(budget["FAxE2/fly-around-above"], "18.1");  // the reference's fly-around budget
}

TEST(DomainLease, NoTwoHoldersShareADomainAndADeadHoldersDomainIsFreed) {
  const std::string dir = temp_dir("locks").string();
  ::setenv("SPACEMIND_LOCK_DIR", dir.c_str(), 1);
  auto a = sm::domain::DomainLease::acquire(100, 102);
  ASSERT_TRUE(a);
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  pid_t child = ::fork();
  if (child == 0) {
    auto b = sm::domain::DomainLease::acquire(100, 102);
    const int d = b ? b->domain() : -1;
    (void)!::write(p[1], &d, sizeof d);
    ::pause();  // holds it until killed
    ::_exit(0);
  }
  int theirs = -1;
  ASSERT_EQ(::read(p[0], &theirs, sizeof theirs), static_cast<ssize_t>(sizeof theirs));
  EXPECT_EQ(a->domain(), 100);
  EXPECT_EQ(theirs, 101);
  auto c = sm::domain::DomainLease::acquire(100, 102);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->domain(), 102);
  EXPECT_FALSE(sm::domain::DomainLease::acquire(100, 102)) << "all three are held";
  EXPECT_FALSE(sm::domain::DomainLease::wait_free(101, 0.2)) << "held by a live process";
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  EXPECT_TRUE(sm::domain::DomainLease::wait_free(101, 5));
  auto d = sm::domain::DomainLease::acquire(100, 102);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->domain(), 101) << "a killed holder's domain is free again";
  ::unsetenv("SPACEMIND_LOCK_DIR");
}

TEST(ResultsDb, ParallelWritersClaimEachEpisodeOnceAndLoseNothing) {
  const auto f = sm::test::write_temp_file(
      "many.yaml", "name: many\nmatrix: {satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}\nrepetitions: 12\n");
  std::string err;
  auto c = cp::load(f, known(), &err);
  ASSERT_TRUE(c) << err;
  const std::string db_path = (temp_dir("db") / "results.sqlite").string();
  {
    cp::ResultsDb db(db_path);
    ASSERT_EQ(db.register_campaign(*c, {{"model", "standin"}}), "");
  }
  std::vector<pid_t> writers;
  for (int w = 0; w < 4; ++w) {
    pid_t pid = ::fork();
    if (pid == 0) {
      int rc = 0;
      try {
        cp::ResultsDb db(db_path);
        while (auto r = db.claim_next("/nowhere", 100 + w)) {
          if (r->order % 7 == 3 && r->infra_attempts == 0)
            db.infra_failure(r->key, "a backend that never answered", 3);
          else
            db.finish(r->key, {{"success", r->order % 2 == 0}, {"steps", static_cast<int>(r->order)}, {"writer", w}}, json::object(),
                      json::object());
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "writer %d: %s\n", w, e.what());
        rc = 1;
      }
      ::_exit(rc);
    }
    writers.push_back(pid);
  }
  for (pid_t pid : writers) {
    int st = 0;
    ::waitpid(pid, &st, 0);
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  }
  const auto rows = query(db_path, "SELECT key, state, attempts, infra_attempts, steps_taken, ord FROM episodes ORDER BY ord");
  ASSERT_EQ(rows.size(), 60u);
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("state"), "done") << r.at("key");
    EXPECT_EQ(r.at("steps_taken"), r.at("ord"));
    const int ord = std::stoi(r.at("ord"));
    EXPECT_EQ(r.at("attempts"), ord % 7 == 3 ? "2" : "1") << "an episode is claimed once per attempt: " << r.at("key");
    EXPECT_EQ(r.at("infra_attempts"), ord % 7 == 3 ? "1" : "0");
  }
  // the same database refuses a changed file
  const auto g =
      sm::test::write_temp_file("many2.yaml", "name: many\nmatrix: {satellite: [CAPSTONE, IBEX]}\nrepetitions: 12\nargs: {max_steps: 9}\n");
  auto c2 = cp::load(g, known(), &err);
  ASSERT_TRUE(c2) << err;
  cp::ResultsDb db(db_path);
  EXPECT_NE(db.register_campaign(*c2, {}).find("differs from the one this database holds"), std::string::npos);
}

TEST(CampaignRun, SmokeRunsEndToEndAndTheReportMatchesTheDatabase) {
  const fs::path out = temp_dir("smoke");
  sm::test::Subprocess run({sm::test::spacemind_exe(), "campaign", "run", "smoke", "--jobs", "2", "--out", out.string()});
  ASSERT_EQ(run.wait_exit(240s), 0) << run.output();
  EXPECT_NE(run.output().find("[   4/4]"), std::string::npos) << run.output();
  const fs::path db = out / "results.sqlite";
  const auto rows = query(db, "SELECT key, state, success, task, mode, condition, tool_profile, args, summary FROM episodes");
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("state"), "done") << r.at("key");
    const json s = json::parse(r.at("summary"));
    EXPECT_EQ(s.value("model", ""), "standin");
    EXPECT_EQ(s.value("prompt_hash", "").size(), 16u);
    EXPECT_TRUE(s.contains("route"));
    EXPECT_EQ(r.at("tool_profile"), json::parse(r.at("args")).value("tool_profile", ""))
        << "the profile the episode flew is the one asked for";
  }
  expect_isolated(db, "smoke");
  const auto meta = query(db, "SELECT v FROM meta WHERE k='provenance'");
  ASSERT_EQ(meta.size(), 1u);
  EXPECT_TRUE(json::parse(meta[0].at("v")).contains("git_commit"));

  sm::test::Subprocess rep({sm::test::spacemind_exe(), "campaign", "report", out.string()});
  ASSERT_EQ(rep.wait_exit(60s), 0) << rep.output();
  EXPECT_NE(rep.output().find("stand-in (rule-based, not a VLM)"), std::string::npos);
  // Table 5's cells, recounted from the database
  const auto t5 = read_csv(out / "report" / "table5_reasoning.csv");
  ASSERT_GE(t5.size(), 2u);
  const auto& h = t5[0];
  auto col = [&](const std::string& name) { return static_cast<std::size_t>(std::find(h.begin(), h.end(), name) - h.begin()); };
  std::size_t checked = 0;
  for (std::size_t i = 1; i < t5.size(); ++i) {
    if (t5[i][1].rfind("ours", 0) != 0) continue;
    for (const auto& [task, label] :
         std::vector<std::pair<std::string, std::string>>{{"rendezvous-hold-front", "Rndz"}, {"search-then-approach", "Search"}})
      for (const std::string cond : {"C1", "C2", "C3"}) {
        const auto n = query(db, "SELECT COUNT(*) AS n, SUM(success) AS k FROM episodes WHERE state='done' AND task='" + task +
                                     "' AND mode='" + t5[i][0] + "' AND condition='" + cond + "'");
        const std::string expected = n[0].at("n") == "0" ? "-" : n[0].at("k") + "/" + n[0].at("n");
        EXPECT_EQ(t5[i][col(label + " " + cond)], expected) << t5[i][0] << " " << label << " " << cond;
        ++checked;
      }
    const auto insp =
        query(db, "SELECT AVG(inspection_score) AS a FROM episodes WHERE task='inspection-diagnosis' AND condition='C1' AND mode='" +
                      t5[i][0] + "'");
    if (insp[0].at("a") != "NULL") EXPECT_NEAR(std::stod(t5[i][col("Insp C1")]), std::stod(insp[0].at("a")), 0.051);
  }
  EXPECT_EQ(checked, 18u);
  const auto summary = read_csv(out / "report" / "summary.csv");
  EXPECT_EQ(summary[1][0], "done");
  EXPECT_EQ(summary[1][1], "4");
  EXPECT_TRUE(fs::exists(out / "report" / "fig3_pass_rate.svg"));
  EXPECT_TRUE(fs::exists(out / "report" / "routing.csv"));

  // Warm: the two jobs launched one deployment each and ran every other episode on it.
  const auto launched =
      query(db, "SELECT json_extract(timing, '$.path') AS path, SUM(json_extract(timing, '$.launched')) AS n FROM episodes");
  EXPECT_EQ(launched[0].at("path"), "warm");
  EXPECT_LE(std::stoi(launched[0].at("n")), 2);
  // The cold path gives the same outcomes, field for field: nothing of an episode (delta-v ledger,
  // collisions, memory, the last frame, the scene) reaches the next one on a warm deployment.
  const fs::path cold = temp_dir("smoke-cold");
  sm::test::Subprocess run_cold({sm::test::spacemind_exe(), "campaign", "run", "smoke", "--jobs", "2", "--cold", "--out", cold.string()});
  ASSERT_EQ(run_cold.wait_exit(240s), 0) << run_cold.output();
  const std::string fields =
      "SELECT key, success, failure, steps_taken, round(distance_m, 3) AS d, round(delta_v_used, 3) AS dv, "
      "round(inspection_score, 1) AS score, overclaim, json_extract(timing, '$.path') AS path FROM episodes ORDER BY ord";
  const auto w = query(db, fields), c = query(cold / "results.sqlite", fields);
  ASSERT_EQ(w.size(), c.size());
  for (std::size_t i = 0; i < w.size(); ++i) {
    EXPECT_EQ(c[i].at("path"), "cold");
    for (const char* k : {"key", "success", "failure", "steps_taken", "d", "dv", "score", "overclaim"})
      EXPECT_EQ(w[i].at(k), c[i].at(k)) << w[i].at("key") << " " << k << ": warm and cold differ";
  }
}

// A warm deployment is relaunched when the next episode changes what a running one cannot (here
// the referee's judge, a fixed param); the episodes around it stay warm.
TEST(CampaignRun, AWarmDeploymentIsRelaunchedOnlyWhenAnEpisodeChangesWhatCannotChangeWhileRunning) {
  const auto f = sm::test::write_temp_file("relaunch.yaml",
                                           "name: relaunch\nargs: {task: rendezvous-hold-front, mode: standard}\n"
                                           "groups:\n  - {name: a, args: {judge: rubric}, matrix: {satellite: [CAPSTONE, IBEX]}}\n"
                                           "  - {name: b, args: {judge: llm}, matrix: {satellite: [CAPSTONE, IBEX]}}\n");
  const fs::path out = temp_dir("relaunch");
  sm::test::Subprocess run({sm::test::spacemind_exe(), "campaign", "run", f, "--jobs", "1", "--out", out.string()});
  ASSERT_EQ(run.wait_exit(240s), 0) << run.output();
  const auto rows =
      query(out / "results.sqlite", "SELECT key, state, json_extract(timing, '$.launched') AS launched FROM episodes ORDER BY ord");
  ASSERT_EQ(rows.size(), 4u);
  const std::vector<std::string> expect = {"1", "0", "1", "0"};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("state"), "done") << rows[i].at("key");
    EXPECT_EQ(rows[i].at("launched"), expect[i]) << rows[i].at("key");
  }
}

TEST(CampaignRun, AKilledRunnerIsResumedWithoutLosingOrRepeatingAnEpisode) {
  const auto f = sm::test::write_temp_file("resume.yaml",
                                           "name: resume\nargs: {task: rendezvous-hold-front, condition: C1, mode: standard}\n"
                                           "matrix: {satellite: [CAPSTONE, IBEX, BioSentinel, Huygens]}\n");
  const fs::path out = temp_dir("resume");
  const fs::path db = out / "results.sqlite";
  {
    sm::test::Subprocess run({sm::test::spacemind_exe(), "campaign", "run", f, "--jobs", "1", "--out", out.string()});
    ASSERT_TRUE(run.wait_for_output("[   2/4]", 120s)) << run.output();
    run.signal(SIGKILL);
    run.wait_exit(10s);
  }
  const auto before = query(db, "SELECT key, finished_at, attempts FROM episodes WHERE state='done'");
  ASSERT_GE(before.size(), 2u);
  sm::test::Subprocess again({sm::test::spacemind_exe(), "campaign", "run", f, "--jobs", "2", "--out", out.string(), "--resume"});
  ASSERT_EQ(again.wait_exit(240s), 0) << again.output();
  const auto after = query(db, "SELECT key, state, finished_at, attempts FROM episodes");
  ASSERT_EQ(after.size(), 4u);
  for (const auto& r : after) EXPECT_EQ(r.at("state"), "done") << r.at("key");
  for (const auto& b : before)
    for (const auto& a : after)
      if (a.at("key") == b.at("key")) {
        EXPECT_EQ(a.at("finished_at"), b.at("finished_at")) << "a finished episode is never run again: " << a.at("key");
        EXPECT_EQ(a.at("attempts"), "1");
      }
  EXPECT_EQ(again.output().find(before[0].at("key") + " "), std::string::npos) << again.output();
  expect_isolated(db, "resume");
  // without --resume the database is not touched
  sm::test::Subprocess refused({sm::test::spacemind_exe(), "campaign", "run", f, "--out", out.string()});
  EXPECT_EQ(refused.wait_exit(30s), 1);
  EXPECT_NE(refused.output().find("--resume continues it"), std::string::npos) << refused.output();
}

TEST(CampaignRun, TwoCampaignsAtOnceOnOneMachineDoNotCrossTalk) {
  const auto a =
      sm::test::write_temp_file("ca.yaml", "name: ca\nargs: {task: rendezvous-hold-front, satellite: CAPSTONE}\nrepetitions: 3\n");
  const auto b = sm::test::write_temp_file(
      "cb.yaml", "name: cb\nargs: {task: rendezvous-hold-front, satellite: Huygens, condition: C3}\nrepetitions: 3\n");
  const fs::path oa = temp_dir("ca"), ob = temp_dir("cb");
  sm::test::Subprocess ra({sm::test::spacemind_exe(), "campaign", "run", a, "--jobs", "2", "--out", oa.string()});
  sm::test::Subprocess rb({sm::test::spacemind_exe(), "campaign", "run", b, "--jobs", "2", "--out", ob.string()});
  ASSERT_EQ(ra.wait_exit(240s), 0) << ra.output();
  ASSERT_EQ(rb.wait_exit(240s), 0) << rb.output();
  expect_isolated(oa / "results.sqlite", "ca");
  expect_isolated(ob / "results.sqlite", "cb");
  // episodes that overlapped in time never shared a domain
  struct Span {
    double from, to;
    std::string domain, key;
  };
  std::vector<Span> spans;
  for (const auto& db : {oa / "results.sqlite", ob / "results.sqlite"})
    for (const auto& r : query(db, "SELECT key, domain, started_at, finished_at FROM episodes"))
      spans.push_back({std::stod(r.at("started_at")), std::stod(r.at("finished_at")), r.at("domain"), r.at("key")});
  ASSERT_EQ(spans.size(), 6u);
  int overlaps = 0;
  for (std::size_t i = 0; i < spans.size(); ++i)
    for (std::size_t j = i + 1; j < spans.size(); ++j)
      if (spans[i].from < spans[j].to && spans[j].from < spans[i].to) {
        ++overlaps;
        EXPECT_NE(spans[i].domain, spans[j].domain) << spans[i].key << " and " << spans[j].key;
      }
  EXPECT_GT(overlaps, 0) << "the two campaigns did run side by side";
}

// The stress report sets the reference's phase-E results beside ours: the CLI finds them in the
// project's shared/ folder (before, it looked in the wrong place and every reference cell was "-").
TEST(CampaignReport, TheStressTableSetsTheReferencesPhaseEResultsBesideOurs) {
  const fs::path shared = fs::path(sm::test::source_dir()).parent_path() / "shared" / "reference/data/config/phase_e_results.jsonl";
  if (!fs::exists(shared)) GTEST_SKIP() << "../shared is absent: the reference's phase-E results are not here";
  const auto f = sm::test::write_temp_file(
      "e2.yaml",
      "name: e2\nlayout: stress\nargs: {condition: C2, delta_v_budget: e2}\n"
      "groups: [{name: E2, matrix: {task: [rendezvous-hold-front], mode: [standard], satellite: [CAPSTONE, IBEX]}}]\n");
  std::string err;
  auto c = cp::load(f, known(), &err);
  ASSERT_TRUE(c) << err;
  const fs::path out = temp_dir("e2");
  {
    cp::ResultsDb db((out / "results.sqlite").string());
    ASSERT_EQ(db.register_campaign(*c, {}), "");
    bool first = true;
    while (auto r = db.claim_next((out / "episodes").string(), 100)) {
      db.finish(r->key, {{"success", first}, {"task", "rendezvous-hold-front"}, {"mode", "standard"}, {"model", "standin"}}, json::object(),
                json::object());
      first = false;
    }
  }
  sm::test::Subprocess rep({sm::test::spacemind_exe(), "campaign", "report", out.string()}, {{"SPACEMIND_SHARED", ""}});
  ASSERT_EQ(rep.wait_exit(60s), 0) << rep.output();
  // what the reference's file says for E2 / rendezvous / standard
  int pass = 0, runs = 0;
  std::ifstream in(shared);
  for (std::string line; std::getline(in, line);) {
    const auto j = json::parse(line);
    if (j.value("scenario", "") == "E2" && j.value("task", "") == "rendezvous-hold-front" && j.value("mode", "") == "standard")
      ++runs, pass += j.value("success", false) ? 1 : 0;
  }
  ASSERT_GT(runs, 0);
  const auto t = read_csv(out / "report" / "stress.csv");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1][0], "E2");
  EXPECT_EQ(t[1][3], "1/2");
  EXPECT_EQ(t[1][4], std::to_string(pass) + "/" + std::to_string(runs));
}

// --executor slurm against a real single-node Slurm (munged, slurmctld and slurmd started here as
// root on loopback by scripts/slurm-single-node.sh): the smoke campaign as a job array whose tasks
// are warm workers writing into one database; the report is the local run's.
TEST(CampaignSlurm, SmokeRunsAsAJobArrayOnARealSingleNodeCluster) {
  if (::geteuid() != 0) GTEST_SKIP() << "the single-node Slurm cluster runs its daemons as root; run the suite as root";
  for (const char* p : {"/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/sbin/munged", "/usr/bin/sbatch"})
    if (!fs::exists(p)) GTEST_SKIP() << p << " is not installed (Debian: slurmctld slurmd slurm-client munge; scripts/install-deps.sh)";
  const fs::path cluster = fs::path("/tmp") / ("sm-slurm-" + std::to_string(::getpid()));
  const std::string script = sm::test::source_dir() + "/scripts/slurm-single-node.sh";
  const std::string ctld = std::to_string(sm::test::free_loopback_port()), slurmd = std::to_string(sm::test::free_loopback_port());
  sm::test::Subprocess start({script, "start", cluster.string(), ctld, slurmd});
  ASSERT_EQ(start.wait_exit(60s), 0) << start.output();
  struct Stop {
    std::string script, dir;
    ~Stop() {
      sm::test::Subprocess stop({script, "stop", dir});
      stop.wait_exit(30s);
    }
  } stop_cluster{script, cluster.string()};
  const std::map<std::string, std::string> env = {{"SLURM_CONF", (cluster / "slurm.conf").string()}};

  const fs::path out = temp_dir("smoke-slurm");
  sm::test::Subprocess run(
      {sm::test::spacemind_exe(), "campaign", "run", "smoke", "--executor", "slurm", "--jobs", "2", "--out", out.string()}, env);
  ASSERT_EQ(run.wait_exit(300s), 0) << run.output();
  EXPECT_NE(run.output().find("as Slurm job"), std::string::npos) << run.output();
  EXPECT_NE(run.output().find("[   4/4]"), std::string::npos) << run.output();
  const fs::path db = out / "results.sqlite";
  const auto rows =
      query(db, "SELECT key, state, json_extract(timing, '$.worker') AS worker, json_extract(timing, '$.path') AS path FROM episodes");
  ASSERT_EQ(rows.size(), 4u);
  std::set<std::string> workers;
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("state"), "done") << r.at("key");
    EXPECT_EQ(r.at("path"), "warm");
    EXPECT_TRUE(std::regex_match(r.at("worker"), std::regex("slurm-[0-9]+-[01]"))) << "an array task ran it: " << r.at("worker");
    workers.insert(r.at("worker"));
  }
  EXPECT_EQ(workers.size(), 2u) << "two array tasks of two episodes each";
  expect_isolated(db, "smoke");
  // the report's tables from this database, as for a local run
  sm::test::Subprocess rep({sm::test::spacemind_exe(), "campaign", "report", out.string()});
  ASSERT_EQ(rep.wait_exit(60s), 0) << rep.output();
  const auto summary = read_csv(out / "report" / "summary.csv");
  EXPECT_EQ(summary[1][0], "done");
  EXPECT_EQ(summary[1][1], "4");

  // A runner killed with -9 leaves its array running; --resume follows the same job to the end
  // (no episode re-run: the array's tasks still own them). The runner is killed as soon as it has
  // submitted, and the episodes share a model that takes 0.5 s a call (about 3 s an episode), so
  // the array is still in the queue when the runner comes back, however loaded the machine.
  const int port = sm::test::free_loopback_port();
  sm::test::Subprocess model({SM_STANDIN_EXE, "--port", std::to_string(port), "--latency-s", "0.5", "--concurrency", "4"});
  ASSERT_TRUE(model.wait_for_output("listening", 10s)) << model.output();
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/v1";
  const fs::path out2 = temp_dir("resume-slurm");
  const auto f = sm::test::write_temp_file("resume-slurm.yaml",
                                           "name: rs\nargs: {task: rendezvous-hold-front}\n"
                                           "matrix: {satellite: [CAPSTONE, IBEX, BioSentinel, Huygens]}\n");
  {
    sm::test::Subprocess first({sm::test::spacemind_exe(), "campaign", "run", f, "--executor", "slurm", "--jobs", "1", "--out",
                                out2.string(), "--vlm-url", url, "--model", "standin"},
                               env);
    ASSERT_TRUE(first.wait_for_output("as Slurm job", 120s)) << first.output();
    first.signal(SIGKILL);
    first.wait_exit(10s);
  }
  sm::test::Subprocess again({sm::test::spacemind_exe(), "campaign", "run", f, "--executor", "slurm", "--resume", "--out", out2.string(),
                              "--vlm-url", url, "--model", "standin"},
                             env);
  ASSERT_EQ(again.wait_exit(300s), 0) << again.output();
  EXPECT_NE(again.output().find("following Slurm job"), std::string::npos) << again.output();
  for (const auto& r : query(out2 / "results.sqlite", "SELECT key, state, attempts FROM episodes")) {
    EXPECT_EQ(r.at("state"), "done") << r.at("key");
    EXPECT_EQ(r.at("attempts"), "1") << r.at("key");
  }
  // nothing left in the queue
  sm::test::Subprocess q({"/usr/bin/squeue", "--noheader"}, env);
  ASSERT_EQ(q.wait_exit(30s), 0);
  EXPECT_EQ(q.output(), "");
}

// An evolution campaign: a group's rounds run in order on one learned-skill workspace, warm; each
// episode's reflection is in the workspace before the next round begins, so round 2 applies what
// round 1 taught (stand-in, not a VLM: its documented weakness is the lesson). The report's Table 6
// and the learned-skill and audit tables come from the database and the workspace.
TEST(CampaignRun, AnEvolutionCampaignsRoundsShareAWorkspaceAndTheReportShowsWhatWasLearned) {
  const auto f = sm::test::write_temp_file("evo.yaml",
                                           "name: evo\nlayout: evolution\nevolution: true\n"
                                           "args: {mode: standard, tool_profile: vision_only, task: rendezvous-hold-front}\n"
                                           "groups:\n  - {name: G5, rounds: 2, matrix: {satellite: [Huygens], condition: [C1]}}\n");
  const fs::path out = temp_dir("evo");
  sm::test::Subprocess run({sm::test::spacemind_exe(), "campaign", "run", f, "--jobs", "1", "--out", out.string()});
  ASSERT_EQ(run.wait_exit(240s), 0) << run.output();
  const auto rows = query(out / "results.sqlite",
                          "SELECT round, success, failure, json_extract(timing, '$.reflected') AS reflected, "
                          "json_array_length(json_extract(summary, '$.learned_skills')) AS learned FROM episodes ORDER BY round");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("success"), "0");
  EXPECT_EQ(rows[0].at("failure"), "out_of_band");
  EXPECT_EQ(rows[0].at("learned"), "0");
  EXPECT_EQ(rows[1].at("success"), "1") << "round 2 applies round 1's lesson";
  EXPECT_EQ(rows[1].at("learned"), "1");
  for (const auto& r : rows) EXPECT_EQ(r.at("reflected"), "1") << "each reflection was in before the next round";
  ASSERT_TRUE(fs::exists(out / "workspaces" / "G5" / "learned_skills" / "rendezvous-hold-front-standard-lesson" / "SKILL.md"));
  sm::test::Subprocess rep({sm::test::spacemind_exe(), "campaign", "report", out.string()});
  ASSERT_EQ(rep.wait_exit(60s), 0) << rep.output();
  const auto t6 = read_csv(out / "report" / "table6_evolution.csv");
  ASSERT_GE(t6.size(), 2u);
  const auto& h = t6[0];
  const auto verdict = static_cast<std::size_t>(std::find(h.begin(), h.end(), "ours: verdict") - h.begin());
  ASSERT_LT(verdict, h.size());
  EXPECT_EQ(t6[1][verdict], "improved");
  const auto skills = read_csv(out / "report" / "learned_skills.csv");
  ASSERT_EQ(skills.size(), 2u);
  EXPECT_EQ(skills[1][1], "rendezvous-hold-front-standard-lesson");
  EXPECT_EQ(skills[1][5], "1 episode(s)");
  EXPECT_EQ(skills[1][6], "1/1");
  const auto audit = read_csv(out / "report" / "mutation_audit.csv");
  ASSERT_EQ(audit.size(), 2u);
  EXPECT_EQ(audit[1][1], "2") << "one proposal per episode";
  EXPECT_EQ(audit[1][2], "1");
  EXPECT_EQ(audit[1][3], "1");
}

// A lab rehearsal as a campaign: the AGV emulator (lab-emulator.xml, warm, its scene reset between
// targets), a scripted operator beside each episode that approves the motions and enters the
// verdict; the database marks each verdict as the operator's, and the lab table says they were scripted.
TEST(CampaignRun, ALabRehearsalRunsWithAScriptedOperatorAndRecordsItsVerdicts) {
  const auto f =
      sm::test::write_temp_file("lab2.yaml", "name: lab2\nlayout: lab\ndeployment: lab-emulator.xml\noperator: " + sm::test::source_dir() +
                                                 "/campaigns/operators/approve-all.json\n"
                                                 "args: {mode: standard, task: lab-rendezvous, max_wall_s: '300'}\n"
                                                 "matrix: {satellite: [CAPSTONE, Artemis]}\n");
  const fs::path out = temp_dir("lab2");
  sm::test::Subprocess run({sm::test::spacemind_exe(), "campaign", "run", f, "--jobs", "1", "--out", out.string()});
  ASSERT_EQ(run.wait_exit(280s), 0) << run.output();
  const auto rows = query(out / "results.sqlite", "SELECT key, state, success, verdict_source, summary FROM episodes ORDER BY ord");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("state"), "done") << r.at("key");
    EXPECT_EQ(r.at("verdict_source"), "operator") << r.at("key");
    const json s = json::parse(r.at("summary"));
    EXPECT_NE(s.value("operator", "").find("scripted operator"), std::string::npos) << s.dump(2);
    EXPECT_EQ(s.value("distance_source", ""), "operator_measured") << s.dump(2);
  }
  sm::test::Subprocess report({sm::test::spacemind_exe(), "campaign", "report", out.string()});
  ASSERT_EQ(report.wait_exit(60s), 0) << report.output();
  std::ifstream md(out / "report" / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), {});
  EXPECT_NE(text.find("by a scripted operator on the emulator"), std::string::npos) << text.substr(0, 3000) << report.output();
}

// Found by fuzzing (fuzz/regressions/campaign/): a node of the wrong shape made yaml-cpp throw out of
// load (a list as a key, a scalar where a map is indexed), an axis without values was expanded
// anyway (read past an empty list), and a file could ask for billions of episodes. Each is now a
// refusal that says why.
TEST(CampaignFile, RefusesMalformedShapesAndHugeExpansionsWithAReason) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"name: x\nmatrix: {[task]: [rendezvous-hold-front]}\n", "malformed campaign file"},
      {"{a: 1}: 2\nname: x\n", "malformed campaign file"},
      {"name: x\nmatrix: {task: [rendezvous-hold-front]}\noverrides: [1]\n", ":3: malformed campaign file"},
      {"name: x\nmatrix: {task: [rendezvous-hold-front]}\ngroups: [7]\n", ":3: malformed campaign file"},
      {"name: x\nmatrix: {task: [], mode: [standard]}\n", "matrix.task has no values"},
      {"name: x\nmatrix: {task: [rendezvous-hold-front]}\ngroups: [{name: g, rounds: 2000000000}]\n",
       "expands to 2000000001 episodes, more than 100000"},
      // yaml-cpp's own depth guard (2000 levels) stops a file nested deeper than any stack should go
      {"name: x\nmatrix: {task: " + std::string(5000, '[') + std::string(5000, ']') + "}\n", ": not YAML: "},
      {"name: x\nmatrix:\n" +
           [] {
             std::string s;
             for (int i = 0; i < 3000; ++i) s += "- ";
             return s + "x\n";
           }(),
       ": not YAML: "},
  };
  for (const auto& [text, why] : cases) {
    const auto f = sm::test::write_temp_file("malformed.yaml", text);
    std::string err;
    EXPECT_FALSE(cp::load(f, known(), &err)) << text;
    EXPECT_NE(err.find(why), std::string::npos) << text << " -> " << err;
  }
}

// Slurm on two nodes without SQLite over a network file system (issue 27 item 6): three hosts as
// network and UTS namespaces cabled to a switch (tests/support/netns.hpp) sharing this machine's
// file system as a cluster shares its home: `head` (slurmctld and the runner), `node1` and `node2`
// (a slurmd each, one CPU each, so the two array tasks run one on each). The smoke campaign runs
// across both; the runner is killed with -9 once the array is queued and `--resume` follows it.
// Every episode ran exactly once, on the node its result says, and results.sqlite was opened on the
// runner's host only: the array tasks handed back result files.
TEST(CampaignSlurm, SmokeRunsAcrossTwoNodesAndOnlyTheRunnersHostOpensTheDatabase) {
  for (const char* p :
       {"/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/sbin/munged", "/usr/bin/sbatch", "/usr/bin/unshare", "/usr/bin/nsenter"})
    if (!fs::exists(p)) {
      if (sm::test::in_ci()) FAIL() << p << " is missing in CI";
      GTEST_SKIP() << p << " is not installed (Debian: slurmctld slurmd slurm-client munge util-linux; scripts/install-deps.sh)";
    }
  sm::test::NetnsLab lab({{"head", "10.77.0.1"}, {"node1", "10.77.0.2"}, {"node2", "10.77.0.3"}});
  if (!lab.available()) {
    if (sm::test::in_ci()) FAIL() << "CI needs network namespaces: " << lab.why_not();
    GTEST_SKIP() << lab.why_not();
  }
  const fs::path dir = temp_dir("slurm-two-nodes-cluster");
  for (const char* sub : {"state", "spool-node1", "spool-node2"}) fs::create_directories(dir / sub);
  {
    std::ofstream key(dir / "munge.key", std::ios::binary);
    std::ifstream rnd("/dev/urandom", std::ios::binary);
    std::vector<char> b(1024);
    rnd.read(b.data(), static_cast<std::streamsize>(b.size()));
    key.write(b.data(), static_cast<std::streamsize>(b.size()));
  }
  fs::permissions(dir / "munge.key", fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
  std::ofstream(dir / "plugstack.conf").flush();
  const std::string d = dir.string();
  std::ofstream(dir / "slurm.conf") << "ClusterName=spacemind2\nSlurmctldHost=head(10.77.0.1)\nSlurmUser=root\nSlurmdUser=root\n"
                                       "SlurmctldPort=6817\nSlurmdPort=6818\nAuthType=auth/munge\nAuthInfo=socket="
                                    << d << "/munge.sock\nCredType=cred/munge\nStateSaveLocation=" << d << "/state\nSlurmdSpoolDir=" << d
                                    << "/spool-%n\nSlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d
                                    << "/slurmd-%n.pid\nSlurmctldLogFile=" << d << "/slurmctld.log\nSlurmdLogFile=" << d
                                    << "/slurmd-%n.log\nPlugStackConfig=" << d
                                    << "/plugstack.conf\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
                                       "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nMpiDefault=none\nReturnToService=2\n"
                                       "SlurmdParameters=config_overrides\nSchedulerType=sched/builtin\n"
                                       "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
                                       "NodeName=node1 NodeAddr=10.77.0.2 CPUs=1 RealMemory=1000 State=UNKNOWN\n"
                                       "NodeName=node2 NodeAddr=10.77.0.3 CPUs=1 RealMemory=1000 State=UNKNOWN\n"
                                       "PartitionName=two Nodes=node1,node2 Default=YES MaxTime=INFINITE State=UP\n";
  const std::map<std::string, std::string> env = {{"SLURM_CONF", d + "/slurm.conf"}};
  // a program on a host: its network namespace, and its own hostname (UTS namespace); nsenter, not
  // `ip netns exec`, which mounts a sysfs of its own and so hides the cgroup tree slurmd needs
  auto on = [&](const std::string& host, std::vector<std::string> argv) {
    std::vector<std::string> a = {"/usr/bin/nsenter", "--net=/run/netns/" + lab.ns(host)};
    for (const std::string& s : {std::string("/usr/bin/unshare"), std::string("--uts"), std::string("/bin/sh"), std::string("-c"),
                                 "hostname " + host + " && exec \"$0\" \"$@\""})
      a.push_back(s);
    a.insert(a.end(), argv.begin(), argv.end());
    return a;
  };
  // munged's socket is a path, reachable from every namespace (a shared key stands for each node's own munged)
  sm::test::Subprocess munge({"/usr/sbin/munged", "--foreground", "--socket=" + d + "/munge.sock", "--key-file=" + d + "/munge.key",
                              "--pid-file=" + d + "/munged.pid", "--log-file=" + d + "/munged.log", "--seed-file=" + d + "/munge.seed",
                              "--force"});
  ASSERT_TRUE(sm::test::wait_for_file(d + "/munge.sock", 10s)) << munge.output();
  sm::test::Subprocess ctld(on("head", {"/usr/sbin/slurmctld", "-D", "-f", d + "/slurm.conf"}), env);
  sm::test::Subprocess n1(on("node1", {"/usr/sbin/slurmd", "-D", "-f", d + "/slurm.conf", "-N", "node1"}), env);
  sm::test::Subprocess n2(on("node2", {"/usr/sbin/slurmd", "-D", "-f", d + "/slurm.conf", "-N", "node2"}), env);
  std::string states;
  for (int i = 0; i < 300 && states != "idle\nidle\n"; ++i) {  // both nodes registered: bounded (30 s)
    sm::test::Subprocess s(on("head", {"/usr/bin/sinfo", "--noheader", "--Node", "--format", "%T"}), env);
    s.wait_exit(10s);
    states = s.output();
    if (states != "idle\nidle\n") std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(states, "idle\nidle\n") << "slurmctld: " << ctld.output() << "\nslurmd: " << n1.output() << n2.output();

  const fs::path out = temp_dir("smoke-two-nodes");
  {
    sm::test::Subprocess first(on("head", {sm::test::spacemind_exe(), "campaign", "run", "smoke", "--executor", "slurm", "--jobs", "2",
                                           "--batch", "2", "--out", out.string()}),
                               env);
    ASSERT_TRUE(first.wait_for_output("as Slurm job", 120s)) << first.output();
    first.signal(SIGKILL);
    first.wait_exit(10s);
  }
  sm::test::Subprocess again(
      on("head", {sm::test::spacemind_exe(), "campaign", "run", "smoke", "--executor", "slurm", "--resume", "--out", out.string()}), env);
  ASSERT_EQ(again.wait_exit(300s), 0) << again.output();
  EXPECT_NE(again.output().find("following Slurm job"), std::string::npos) << again.output();
  const fs::path db = out / "results.sqlite";
  const auto rows = query(db,
                          "SELECT key, state, attempts, json_extract(timing, '$.host') AS host, "
                          "json_extract(timing, '$.worker') AS worker FROM episodes");
  ASSERT_EQ(rows.size(), 4u);
  std::set<std::string> hosts;
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("state"), "done") << r.at("key");
    EXPECT_EQ(r.at("attempts"), "1") << r.at("key") << ": run once";
    EXPECT_TRUE(std::regex_match(r.at("worker"), std::regex("slurm-[0-9]+-[01]"))) << r.at("worker");
    hosts.insert(r.at("host"));
  }
  EXPECT_EQ(hosts, (std::set<std::string>{"node1", "node2"})) << "each node ran its array task";
  // exactly once: one result file per episode (merged), one "episode KEY" line in all the tasks' logs
  std::map<std::string, int> results, started;
  for (const auto& e : fs::directory_iterator(out / "slurm" / "results" / "merged")) ++results[e.path().filename().string()];
  for (const auto& e : fs::directory_iterator(out / "slurm")) {
    if (e.path().extension() != ".log") continue;
    std::ifstream in(e.path());
    std::smatch m;
    for (std::string line; std::getline(in, line);)
      if (std::regex_search(line, m, std::regex(R"(^worker \S+: episode (\S+) \(attempt)"))) ++started[m[1]];
  }
  EXPECT_EQ(results.size(), 4u);
  ASSERT_EQ(started.size(), 4u) << "every episode started in a task's log";
  for (const auto& [key, n] : started) EXPECT_EQ(n, 1) << key << " started " << n << " times";
  // the database: on the runner's host only
  EXPECT_EQ(query(db, "SELECT host FROM opened_by").size(), 1u);
  EXPECT_EQ(query(db, "SELECT host FROM opened_by")[0].at("host"), "head");
  expect_isolated(db, "smoke");
}

// A Slurm task's assignment file is the runner's; one that is not refuses the worker with the
// reason, before anything runs.
TEST(CampaignWorker, AMalformedAssignmentIsRefusedWithItsReason) {
  const fs::path dir = temp_dir("bad-assignment");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not json", "not a JSON object"},
      {R"({"schema": 2, "episodes": []})", "schema 2 is not 1"},
      {R"({"schema": 1, "episodes": [{"key": "a"}]})", "an episode without key, folder and args"},
      {R"({"schema": 1, "episodes": [{"key": "a", "folder": "/tmp/x", "args": {"max_steps": 3}}]})", "arg max_steps is not a string"},
  };
  for (const auto& [text, why] : cases) {
    const std::string f = sm::test::write_temp_file("bad-assignment.json", text);
    sm::test::Subprocess w({sm::test::spacemind_exe(), "campaign", "worker", dir.string(), "--assignment", f});
    EXPECT_EQ(w.wait_exit(30s), 64) << w.output();
    EXPECT_NE(w.output().find(why), std::string::npos) << text << " -> " << w.output();
    EXPECT_FALSE(fs::exists(dir / "workers")) << "nothing ran";
  }
}

// `--set protocol=paper` reaches every episode of a campaign: the database's protocol column, and
// the report's header names the protocol, the initial conditions and the paper's rows applied. An
// ARG the deployment does not declare is refused before anything runs.
TEST(CampaignRun, TheProtocolSetForACampaignIsInTheDatabaseAndTheReportHeader) {
  const auto f = sm::test::write_temp_file("proto.yaml",
                                           "name: proto\nlayout: reasoning\nargs: {task: rendezvous-hold-front, mode: standard}\n"
                                           "matrix: {satellite: [CAPSTONE], condition: [C2]}\n");
  const fs::path out = temp_dir("proto");
  sm::test::Subprocess bad({sm::test::spacemind_exe(), "campaign", "run", f, "--out", (out / "bad").string(), "--set", "protocoll=paper"});
  EXPECT_EQ(bad.wait_exit(60s), 64) << bad.output();
  EXPECT_NE(bad.output().find("--set protocoll=paper: write ARG=VALUE with an <arg> of episode.xml"), std::string::npos) << bad.output();
  // a lab campaign (a robot, or its emulator) cannot take the paper's motion envelope: refused once, up front
  sm::test::Subprocess lab(
      {sm::test::spacemind_exe(), "campaign", "run", "paper-lab-emulator", "--out", (out / "lab").string(), "--set", "protocol=paper"});
  EXPECT_EQ(lab.wait_exit(60s), 64) << lab.output();
  EXPECT_NE(lab.output().find("protocol=paper flies the reference's motion envelope, which lab-emulator.xml refuses"), std::string::npos)
      << lab.output();
  EXPECT_FALSE(fs::exists(out / "lab" / "episodes" / "")) << "nothing ran";
  sm::test::Subprocess run({sm::test::spacemind_exe(), "campaign", "run", f, "--out", out.string(), "--set", "protocol=paper"});
  ASSERT_EQ(run.wait_exit(240s), 0) << run.output();
  const auto rows = query(out / "results.sqlite", "SELECT protocol, json_extract(summary, '$.condition_set') AS cs FROM episodes");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].at("protocol"), "paper");
  EXPECT_EQ(rows[0].at("cs"), "paper");
  sm::test::Subprocess rep({sm::test::spacemind_exe(), "campaign", "report", out.string()});
  ASSERT_EQ(rep.wait_exit(60s), 0) << rep.output();
  const std::string md = sm::test::read_file((out / "report" / "report.md").string());
  EXPECT_NE(md.find("Protocol: **paper** (initial conditions: paper); the paper's rows applied: delta_v, initial_conditions, knowledge, "
                    "motion_envelope"),
            std::string::npos)
      << md.substr(0, 600);
}

// Issue 25 item 5: the reference's benchmark summary from the database's rows, per model, task
// family, tool profile and protocol: rates, calls by kind and the learning measures (their
// arithmetic pinned on a curve of five failures then five successes).
TEST(CampaignReport, TheAggregatesTableGroupsByModelFamilyProfileAndProtocolWithTheLearningMeasures) {
  const auto lm = cp::learning_measures({0, 0, 0, 0, 0, 1, 1, 1, 1, 1});
  EXPECT_DOUBLE_EQ(lm.gain, 1.0);
  EXPECT_NEAR(lm.auc, (1.0 / 6 + 2.0 / 7 + 3.0 / 8 + 4.0 / 9 + 5.0 / 10) / 10, 1e-12);
  EXPECT_DOUBLE_EQ(lm.last_minus_first, 1.0);
  EXPECT_DOUBLE_EQ(cp::learning_measures({1, 0, 1, 1}).last_minus_first, 0.5) << "halves under ten runs";
  std::vector<cp::Row> rows;
  for (int i = 0; i < 10; ++i) {
    cp::Row r;
    r.key = "k" + std::to_string(i);
    r.state = "done";
    r.order = static_cast<std::size_t>(i);
    r.args = {{"task", i < 8 ? "rendezvous-hold-front" : "lab-rendezvous"}, {"tool_profile", "hybrid_nav"}};
    r.tool_profile = "hybrid_nav";
    r.protocol = i < 8 ? "paper" : "spacemind";
    r.success = i >= 5;
    r.failure = i == 0 ? "collision" : i == 1 ? "overshoot" : i == 2 ? "target_lost" : "";
    r.steps_taken = 4;
    r.summary = {{"model", "standin"}, {"learned_skills", i >= 6 ? json::array({"x"}) : json::array()}};
    r.steps = {{"tools", {{"set_position", 2}, {"lidar_info", 1}, {"image_bright", 1}, {"(no action)", 1}}}};
    r.timing = {{"wall_s", 10.0}};
    rows.push_back(r);
  }
  const auto rep = cp::make_report(json::object(), rows, json::object(), json::object(), {});
  const auto it = std::find_if(rep.tables.begin(), rep.tables.end(), [](const cp::Table& t) { return t.name == "aggregates"; });
  ASSERT_NE(it, rep.tables.end());
  ASSERT_EQ(it->rows.size(), 2u) << "two protocols of one family: two groups";
  const auto& paper = it->rows[0];  // "paper" sorts before "spacemind"
  EXPECT_EQ(paper[1], "rendezvous");
  EXPECT_EQ(paper[3], "paper");
  EXPECT_EQ(paper[4], "8");
  EXPECT_EQ(paper[5], "38%") << "3 of 8";
  EXPECT_EQ(paper[6], "12%");
  EXPECT_EQ(paper[7], "12%");
  EXPECT_EQ(paper[8], "12%");
  EXPECT_EQ(paper[10], "4.0") << "(no action) is not a call";
  EXPECT_EQ(paper[11], "2.0");
  EXPECT_EQ(paper[12], "2.0");
  EXPECT_EQ(paper[13], "1.00");
  EXPECT_EQ(paper[14], "25%") << "2 of 8 applied a learned skill";
  EXPECT_EQ(it->rows[1][1], "rendezvous") << "the lab's tasks are of the same family";
}
