// The fault matrix (issue 16 item 3): whole episodes through `spacemind run`, each with one fault
// injected mid-episode: kill -9 of every process and service of the episode deployment, Redis
// restarted, the model endpoint stalling, the episode folder's disk filling up, SIGSTOP of a
// component process. Each row states its expected outcome and its time bound here, in the test
// (never discovered), and prints one machine-readable line for scripts/fault-matrix.sh:
//   FAULT-ROW|<row>|<fault>|<expected>|<observed>|<seconds>|<pass or FAIL>
// Every row also checks that the episode folder holds a summary.json that parses (but on the full
// disk, where none can be written: there, a clear error naming the problem) and that no process
// of the deployment outlives the episode.
//
// The decisions (what a flight-software engineer expects of each fault):
// - io (gateway_redis) and flight (perception, control, knowledge, tools) and the skill gateway
//   are restarted per their policy (restart="on-failure"; the gateway is stateless after routing):
//   the episode goes on and ends well -> "success". Also when io dies with a motion command on its
//   way (the command is lost with it): control sends the same command once more half-way through
//   its observation timeout, and the restarted gateway forwards it (only once: it dedupes by the
//   command's stamp, kept in Redis) -> "success".
// - agent, memory (the model's step history) and referee hold the episode's state: their policy is
//   never, they are required, so the launcher ends the deployment -> "process_failed", named in
//   summary.json by spacemind run (verdict_source "launcher").
// - a service (redis-server, the simulator, the model server) has no restart: the launcher ends the
//   deployment -> "service_failed" (naming the service), never a hang. A Redis restarted on the same
//   port is the same fault: the contract's state (the latest frame and pose, the simulator's
//   subscriptions) is gone with the old instance, so the episode cannot be judged -> "service_failed".
// - the model endpoint stalling (SIGSTOP of the stand-in for 10 s, shorter than the client's 30 s
//   timeout): the call in flight is answered when it resumes -> "success".
// - SIGSTOP of flight for 10 s: health reports it silent after 2.5 s, the launcher kills it so its
//   restart policy applies -> "success". SIGSTOP of the agent: the same kill, and its policy is
//   never -> "process_failed".
// - the disk full: every writer writes whole records or nothing (temp + fsync + rename, or an
//   append cut back to its size); spacemind run names the problem (summary.json cannot be written:
//   No space left on device) and exits 1 -> "summary_not_written", no torn file.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

std::size_t complete_lines(const fs::path& p) {
  std::ifstream in(p);
  std::size_t n = 0;
  for (std::string l; std::getline(in, l);) n += l.empty() ? 0 : 1;
  return n;
}

bool alive(pid_t pid) {
  if (::kill(pid, 0) != 0 && errno == ESRCH) return false;
  // a zombie is gone too (only its parent's wait is missing)
  std::ifstream st("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(st)), {});
  auto rp = s.rfind(')');
  return !(rp != std::string::npos && rp + 2 < s.size() && s[rp + 2] == 'Z');
}

// One episode under `spacemind run`, in a folder of its own.
class FaultEpisode {
 public:
  FaultEpisode(const std::string& name, std::vector<std::string> args, const fs::path& dir = {}) {
    dir_ = dir.empty() ? fs::path(sm::test::write_temp_file("faults/.keep", "")).parent_path() / name : dir;
    std::vector<std::string> argv = {sm::test::spacemind_exe(),
                                     "run",
                                     "--domain",
                                     std::to_string(sm::test::unique_domain()),
                                     "--out",
                                     dir_.string(),
                                     "--timeout",
                                     "240"};
    argv.insert(argv.end(), args.begin(), args.end());
    proc_ = std::make_unique<sm::test::Subprocess>(argv);
  }
  ~FaultEpisode() {
    if (proc_ && proc_->running()) {
      proc_->signal(SIGINT);
      if (proc_->wait_exit(40s) == -1) proc_->signal(SIGKILL);
    }
  }
  const fs::path& dir() const { return dir_; }
  std::string output() const { return proc_->output(); }
  std::string log() const { return read_file(dir_ / "launch.log"); }

  // Waits until steps.jsonl holds n records (the episode's own progress, not a sleep).
  bool wait_steps(std::size_t n, std::chrono::seconds limit) {
    const auto by = Clock::now() + limit;
    while (Clock::now() < by) {
      if (complete_lines(dir_ / "steps.jsonl") >= n) return true;
      if (!proc_->running()) return false;
      std::this_thread::sleep_for(100ms);  // polling a file the episode appends to, bounded
    }
    return false;
  }
  // The pid of the latest start of a process or service of the deployment (launch.log).
  pid_t pid_of(const std::string& name) const {
    const std::string l = log();
    std::regex re("started (?:process|service) " + name + " \\(pid (\\d+)\\)");
    pid_t pid = -1;
    for (std::sregex_iterator it(l.begin(), l.end(), re), end; it != end; ++it) pid = std::stoi((*it)[1]);
    return pid;
  }
  std::vector<pid_t> all_pids() const {
    const std::string l = log();
    std::regex re("started (?:process|service) \\S+ \\(pid (\\d+)\\)");
    std::vector<pid_t> out;
    for (std::sregex_iterator it(l.begin(), l.end(), re), end; it != end; ++it) out.push_back(std::stoi((*it)[1]));
    return out;
  }
  int finish(std::chrono::seconds limit) {
    rc_ = proc_->wait_exit(limit);
    std::ifstream s(dir_ / "summary.json");
    if (s) summary_ = json::parse(s, nullptr, false);
    return rc_;
  }
  // Whether the episode had its verdict already (the referee's event, or any summary.json).
  bool judged() const { return fs::exists(dir_ / "summary.json") || log().find("episode_judged") != std::string::npos; }
  std::size_t steps() const { return complete_lines(dir_ / "steps.jsonl"); }
  const json& summary() const { return summary_; }
  int rc() const { return rc_; }
  bool summary_ok() const { return summary_.is_object() && summary_.contains("success"); }
  std::string outcome() const {
    if (rc_ == -1) return "hang (no exit)";
    if (!summary_ok()) return "no summary.json";
    return summary_["success"] == true ? "success" : summary_.value("failure", "(unnamed)");
  }
  std::string why() const {
    std::string tail = log();
    if (tail.size() > 5000) tail = tail.substr(tail.size() - 5000);
    return output() + "\n--- launch.log (tail) ---\n" + tail;
  }

 private:
  fs::path dir_;
  std::unique_ptr<sm::test::Subprocess> proc_;
  json summary_;
  int rc_ = -2;
};

class FaultMatrix : public ::testing::Test {
 protected:
  // row: short name; fault: what is injected; expected: "success" (recovered) or the named outcome
  void row(std::string name, std::string fault, std::string expected, double bound_s) {
    row_ = std::move(name);
    fault_ = std::move(fault);
    expected_ = std::move(expected);
    bound_s_ = bound_s;
    t0_ = Clock::now();
  }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }
  void TearDown() override {
    if (row_.empty()) return;
    char secs[32];
    std::snprintf(secs, sizeof secs, "%.1f", elapsed());
    std::printf("FAULT-ROW|%s|%s|%s (<= %.0f s)|%s|%s|%s\n", row_.c_str(), fault_.c_str(), expected_.c_str(), bound_s_,
                observed_.empty() ? "(no result)" : observed_.c_str(), secs, HasFailure() ? "FAIL" : (IsSkipped() ? "skipped" : "pass"));
    std::fflush(stdout);
  }

  // The common checks: a clean exit within the bound, the expected outcome in a summary.json that
  // parses, and no process of the deployment left behind.
  void expect_outcome(FaultEpisode& e, double bound_s) {
    const auto limit = std::chrono::seconds(static_cast<long>(bound_s - elapsed()) + 1);
    e.finish(limit > 1s ? limit : 1s);
    observed_ = e.outcome();
    ASSERT_NE(e.rc(), -1) << "a hang: no exit within the row's bound of " << bound_s << " s\n" << e.why();
    EXPECT_LE(elapsed(), bound_s) << e.why();
    ASSERT_TRUE(e.summary_ok()) << "summary.json missing or torn\n" << e.why();
    EXPECT_EQ(e.outcome(), expected_) << e.summary().dump(2) << "\n" << e.why();
    if (expected_ == "success") {
      EXPECT_EQ(e.rc(), 0) << e.why();
      EXPECT_GT(e.steps(), steps_at_fault_) << "a recovered episode flies on after the fault (" << steps_at_fault_
                                            << " step(s) at the fault)\n"
                                            << e.why();
    } else {
      EXPECT_NE(e.rc(), 0) << e.why();
      EXPECT_FALSE(e.summary().value("detail", "").empty()) << "a named outcome says what happened";
      EXPECT_NE(e.output().find("OUTCOME: FAILURE - " + expected_), std::string::npos) << e.output();
    }
    no_orphans(e);
  }
  void no_orphans(const FaultEpisode& e) {
    const auto pids = e.all_pids();
    EXPECT_FALSE(pids.empty()) << e.why();
    for (pid_t p : pids) EXPECT_FALSE(alive(p)) << "pid " << p << " of the deployment outlived the episode\n" << e.log();
  }

  // kill -9 of one process or service after a few steps.
  void kill_row(const std::string& name, const std::string& target, const std::string& expected, double bound_s,
                std::vector<std::string> args = {}) {
    row(name, "kill -9 " + target + " after step 2", expected, bound_s);
    FaultEpisode e(name, paced(std::move(args)));
    ASSERT_TRUE(e.wait_steps(2, 90s)) << e.why();
    const pid_t pid = e.pid_of(target);
    ASSERT_GT(pid, 0) << "no pid for " << target << " in launch.log\n" << e.why();
    ASSERT_EQ(::kill(pid, SIGKILL), 0) << std::strerror(errno);
    fault_landed(e);
    expect_outcome(e, bound_s);
  }

  // kill -9 of io while a motion command is on its way to it: stopped at step 2, killed once the
  // model has made its next decision (the motion goes out to a gateway that never forwards it).
  void kill_in_flight_row(const std::string& name, const std::string& target, const std::string& expected, double bound_s) {
    row(name, "kill -9 " + target + " with a motion on its way (SIGSTOP after step 2, SIGKILL after decision 3)", expected, bound_s);
    // the model takes 2 s per call: the SIGSTOP lands before decision 3 and its command
    FaultEpisode e(name, {"--set", "standin_latency=2"});
    ASSERT_TRUE(e.wait_steps(2, 90s)) << e.why();
    const pid_t pid = e.pid_of(target);
    ASSERT_GT(pid, 0) << e.why();
    auto decisions = [&] {
      const std::string l = e.log();
      std::size_t n = 0;
      for (auto at = l.find("call=decision"); at != std::string::npos; at = l.find("call=decision", at + 1)) ++n;
      return n;
    };
    ASSERT_EQ(::kill(pid, SIGSTOP), 0);
    ASSERT_LE(decisions(), 2u) << "decision 3 came before the SIGSTOP: the row would not test a lost command\n" << e.why();
    const auto by = Clock::now() + 30s;
    while (decisions() < 3 && Clock::now() < by) std::this_thread::sleep_for(20ms);  // polling launch.log, bounded
    ASSERT_GE(decisions(), 3u) << "no decision 3\n" << e.why();
    std::this_thread::sleep_for(200ms);  // the fault: the command is written to the stopped gateway meanwhile
    // (health may have reported the stopped gateway silent already, and the launcher killed it)
    ASSERT_TRUE(::kill(pid, SIGKILL) == 0 || errno == ESRCH) << std::strerror(errno);
    expect_outcome(e, bound_s);
    EXPECT_NE(e.log().find("motion_resent"), std::string::npos) << "control sent the lost command again\n" << e.why();
  }

  // Called right after the fault is injected: it must land while the episode is still flying, or
  // the row tests nothing (an unpaced stand-in ends a short episode within a second of step 2).
  void fault_landed(const FaultEpisode& e) {
    steps_at_fault_ = e.steps();
    ASSERT_FALSE(e.judged()) << "the episode was judged before the fault landed: the row would test nothing\n" << e.why();
  }

  // The model takes 1 s a call: the episode's remaining decisions (about 4 after step 2) outlast
  // the fault's injection by seconds, also on a fast machine.
  static std::vector<std::string> paced(std::vector<std::string> args) {
    args.insert(args.end(), {"--set", "standin_latency=1"});
    return args;
  }
  std::vector<std::string> split() const { return {"--deployment", sm::test::source_dir() + "/tests/data/faults/episode-split.xml"}; }

  std::string row_, fault_, expected_, observed_;
  double bound_s_ = 0;
  std::size_t steps_at_fault_ = 0;
  Clock::time_point t0_ = Clock::now();
};

// ---------------------------------------------------------------------------- kill -9 mid-episode
// Bounds: a recovered row is a whole short episode (5 steps) plus a restart (0.3 s) and a
// rediscovery; a named row ends within the launcher's stop (8 s SIGTERM grace + 2 s) of the kill.

TEST_F(FaultMatrix, KillIo) { kill_row("kill-io", "io", "success", 150); }
TEST_F(FaultMatrix, KillIoWithACommandOnItsWay) { kill_in_flight_row("kill-io-in-flight", "io", "success", 150); }
TEST_F(FaultMatrix, KillFlight) { kill_row("kill-flight", "flight", "success", 150); }
TEST_F(FaultMatrix, KillAgent) { kill_row("kill-agent", "agent", "process_failed", 120); }
TEST_F(FaultMatrix, KillMemory) { kill_row("kill-memory", "memory", "process_failed", 120, split()); }
TEST_F(FaultMatrix, KillSkillGateway) { kill_row("kill-skill-gateway", "skill_gateway", "success", 150, split()); }
TEST_F(FaultMatrix, KillReferee) { kill_row("kill-referee", "referee", "process_failed", 120); }
TEST_F(FaultMatrix, KillModelServer) { kill_row("kill-vlm", "vlm", "service_failed", 120); }
TEST_F(FaultMatrix, KillSimulator) { kill_row("kill-sim", "sim", "service_failed", 120); }
TEST_F(FaultMatrix, KillRedis) { kill_row("kill-redis", "redis", "service_failed", 120); }

// --------------------------------------------------------------------------- Redis restarted
TEST_F(FaultMatrix, RedisRestartedOnTheSamePort) {
  row("redis-restart", "kill -9 redis-server, start a new one on its port at once", "service_failed", 120);
  FaultEpisode e("redis-restart", paced({}));
  ASSERT_TRUE(e.wait_steps(2, 90s)) << e.why();
  std::smatch m;
  const std::string l = e.log();
  ASSERT_TRUE(std::regex_search(l, m, std::regex("service redis ready on 127\\.0\\.0\\.1:(\\d+)"))) << e.why();
  const std::string port = m[1];
  const pid_t pid = e.pid_of("redis");
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  fault_landed(e);
  std::unique_ptr<sm::test::Subprocess> again;
  for (int i = 0; i < 50; ++i) {  // the port is free once the old instance is gone
    if (!alive(pid)) break;
    std::this_thread::sleep_for(20ms);  // waiting on the kill to land, bounded
  }
  again = std::make_unique<sm::test::Subprocess>(
      std::vector<std::string>{"/usr/bin/redis-server", "--bind", "127.0.0.1", "--port", port, "--save", "", "--appendonly", "no"});
  expect_outcome(e, 120);
  EXPECT_TRUE(again->wait_for_output("Ready to accept connections", 10s)) << again->output();
  again->signal(SIGTERM);
  EXPECT_NE(again->wait_exit(10s), -1);
}

// ------------------------------------------------------------------------- the model stalling
TEST_F(FaultMatrix, ModelEndpointStallsTenSeconds) {
  row("vlm-stall", "SIGSTOP the model server for 10 s after step 2 (client timeout 30 s)", "success", 160);
  FaultEpisode e("vlm-stall", paced({}));
  ASSERT_TRUE(e.wait_steps(2, 90s)) << e.why();
  const pid_t pid = e.pid_of("vlm");
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::kill(pid, SIGSTOP), 0);
  fault_landed(e);
  std::this_thread::sleep_for(10s);  // the fault itself: a 10 s stall
  ::kill(pid, SIGCONT);
  expect_outcome(e, 160);
  ASSERT_TRUE(e.summary_ok());
}

// ------------------------------------------------------------------ SIGSTOP of a component process
// The fault itself: once step 3 is recorded, the process is stopped for 10 s, then continued.
// Returns its pid, or 0 after a failed assertion.
pid_t stop_ten_seconds_after_step_3(FaultEpisode& e, const std::string& process) {
  if (!e.wait_steps(3, 90s)) {
    ADD_FAILURE() << e.why();
    return 0;
  }
  const pid_t pid = e.pid_of(process);
  if (pid <= 0 || ::kill(pid, SIGSTOP) != 0) {
    ADD_FAILURE() << "no process " << process << " to stop\n" << e.why();
    return 0;
  }
  if (e.judged()) {
    ::kill(pid, SIGCONT);
    ADD_FAILURE() << "the episode was judged before the stop landed: the row would test nothing\n" << e.why();
    return 0;
  }
  std::this_thread::sleep_for(10s);  // stopped for the row's 10 s (the fault's length, not a wait)
  ::kill(pid, SIGCONT);
  return pid;
}

TEST_F(FaultMatrix, FlightStoppedTenSeconds) {
  row("sigstop-flight", "SIGSTOP flight for 10 s after step 3, then SIGCONT", "success", 160);
  // the model takes 2 s per call: by step 3, health has heard flight (it reports silent only a
  // component it has heard; flight is the last process up)
  FaultEpisode e("sigstop-flight", {"--set", "standin_latency=2"});
  const pid_t pid = stop_ten_seconds_after_step_3(e, "flight");
  if (pid <= 0) return;
  expect_outcome(e, 160);
  EXPECT_NE(e.log().find("silent in process flight"), std::string::npos) << "health reported it silent\n" << e.why();
  EXPECT_NE(e.pid_of("flight"), pid) << "the launcher restarted it";
}

TEST_F(FaultMatrix, AgentStoppedTenSeconds) {
  row("sigstop-agent", "SIGSTOP agent for 10 s after step 3, then SIGCONT", "process_failed", 120);
  FaultEpisode e("sigstop-agent", {"--set", "standin_latency=2"});
  if (stop_ten_seconds_after_step_3(e, "agent") <= 0) return;
  expect_outcome(e, 120);
  EXPECT_NE(e.log().find("silent in process agent"), std::string::npos) << "health reported it silent\n" << e.why();
}

// --------------------------------------------------------------------- the episode's disk full
class Tmpfs {
 public:
  explicit Tmpfs(const fs::path& at, const std::string& size) : at_(at) {
    fs::create_directories(at_);
    if (::mount("tmpfs", at_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0)
      mounted_ = true;
    else
      error_ = std::strerror(errno);
  }
  ~Tmpfs() {
    if (mounted_ && ::umount2(at_.c_str(), 0) != 0) ::umount2(at_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }

 private:
  fs::path at_;
  bool mounted_ = false;
  std::string error_;
};

// Fills the file system holding path until a write fails with ENOSPC.
std::string fill(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return std::string("cannot create the filler: ") + std::strerror(errno);
  std::string chunk(1 << 20, 'x');
  for (std::size_t size = chunk.size(); size > 0; size /= 2) {
    for (;;) {
      const ssize_t w = ::write(fd, chunk.data(), size);
      if (w < static_cast<ssize_t>(size)) break;
    }
  }
  ::close(fd);
  return "";
}

TEST_F(FaultMatrix, TheEpisodeDiskFillsUp) {
  row("disk-full", "the episode folder's tmpfs filled to the last byte after step 2", "summary_not_written", 150);
  const fs::path mnt = fs::path(sm::test::write_temp_file("faults/.keep", "")).parent_path() / "tmpfs";
  Tmpfs t(mnt, "64m");
  if (!t.mounted()) {
    observed_ = "skipped";
    GTEST_SKIP() << "cannot mount a tmpfs at " << mnt << " (" << t.error() << "): this row needs root (CAP_SYS_ADMIN)";
  }
  struct Cleanup {
    fs::path filler;
    ~Cleanup() {
      std::error_code ec;
      fs::remove(filler, ec);
    }
  } cleanup{mnt / "filler"};
  {
    // a model that takes 1 s per call: the disk fills between steps, not after the episode ended
    FaultEpisode e("disk-full", {"--set", "standin_latency=1"}, mnt / "ep");
    ASSERT_TRUE(e.wait_steps(2, 90s)) << e.why();
    ASSERT_EQ(fill(cleanup.filler), "");
    e.finish(std::chrono::seconds(140));
    ASSERT_NE(e.rc(), -1) << "a hang\n" << e.output();
    const bool named = e.output().find("could not write " + (e.dir() / "summary.json").string()) != std::string::npos &&
                       e.output().find("No space left on device") != std::string::npos;
    observed_ = e.summary_ok() ? "summary written (" + e.outcome() + ")" : named ? "summary_not_written" : "no summary.json, no error";
    EXPECT_EQ(e.rc(), 1) << "the episode's record is not whole: an error exit\n" << e.output();
    EXPECT_TRUE(named) << "spacemind run names the problem: summary.json, No space left on device\n" << e.output();
    // no torn file: every JSON file parses, every JSONL line is whole, no temp file is left
    std::vector<std::string> torn;
    for (const auto& f : fs::recursive_directory_iterator(e.dir())) {
      if (!f.is_regular_file()) continue;
      const std::string p = f.path().string(), ext = f.path().extension().string();
      if (p.find(".tmp") != std::string::npos) torn.push_back(p + ": a temp file left behind");
      if (ext == ".json" && json::parse(read_file(f.path()), nullptr, false).is_discarded()) torn.push_back(p + ": does not parse");
      if (ext == ".jsonl") {
        const std::string text = read_file(f.path());
        if (!text.empty() && text.back() != '\n') torn.push_back(p + ": the last line is torn");
        std::size_t n = 0;
        std::stringstream ss(text);
        for (std::string l; std::getline(ss, l);)
          if (++n, !l.empty() && json::parse(l, nullptr, false).is_discarded())
            torn.push_back(p + ": line " + std::to_string(n) + " does not parse");
      }
    }
    if (!torn.empty()) observed_ += ", torn: " + torn.front();
    EXPECT_TRUE(torn.empty()) << ::testing::PrintToString(torn);
    EXPECT_LE(elapsed(), 150);
    no_orphans(e);
  }
}

}  // namespace
