// The launcher and health end to end: real processes, a real redis-server, real DDS.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>

#include "spacemind/core/bus.hpp"
#include "spacemind/core/shm.hpp"
#include "spacemind/core/topics.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;

namespace {

std::vector<pid_t> started_pids(const std::string& out) {
  std::vector<pid_t> pids;
  std::regex re("started (?:process|service) \\w+ \\(pid (\\d+)\\)");
  for (std::sregex_iterator it(out.begin(), out.end(), re), end; it != end; ++it) pids.push_back(std::stoi((*it)[1]));
  return pids;
}

bool alive(pid_t pid) { return ::kill(pid, 0) == 0 || errno != ESRCH; }

bool port_open(int port) {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

std::set<std::string> shm_files() {
  auto v = sm::fastdds_shm_files();
  return {v.begin(), v.end()};
}

class LauncherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sm::test::use_loopback_transport();
    domain_ = sm::test::unique_domain();
  }
  std::unique_ptr<sm::test::Subprocess> launch(const std::string& file, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{sm::test::spacemind_exe(), "launch", file, "--domain", std::to_string(domain_)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<sm::test::Subprocess>(argv);
  }
  std::string data(const std::string& name) { return sm::test::source_dir() + "/tests/data/" + name; }
  int domain_ = 0;
};

TEST_F(LauncherTest, DemoStartsExchangesSamplesAndStopsLeavingNothingBehind) {
  const auto shm_before = shm_files();
  auto l = launch(sm::test::source_dir() + "/deployment/demo.xml");
  ASSERT_TRUE(l->wait_for_output("frames received 1", 30s)) << l->output();
  // The frame counter mirrors its count into the redis-server the launcher started for it.
  std::smatch m;
  std::string out = l->output();
  ASSERT_TRUE(std::regex_search(out, m, std::regex("service redis ready on 127\\.0\\.0\\.1:(\\d+)"))) << out;
  const int redis_port = std::stoi(m[1]);
  {
    bool stored = false;
    for (int i = 0; i < 50 && !stored; ++i) {  // the counter writes once per second
      sm::test::Subprocess get({"/usr/bin/redis-cli", "-p", std::to_string(redis_port), "GET", "spacemind:demo:frames_received"});
      ASSERT_EQ(get.wait_exit(5s), 0);
      std::string v = get.output();
      stored = !v.empty() && std::isdigit(static_cast<unsigned char>(v[0])) && std::stoi(v) > 0;
      if (!stored) std::this_thread::sleep_for(100ms);  // polling Redis, which the counter updates at 1 Hz
    }
    EXPECT_TRUE(stored) << "frame count never reached Redis";
  }
  const auto pids = started_pids(l->output());
  ASSERT_EQ(pids.size(), 4u) << "redis + 3 processes: " << l->output();
  for (pid_t p : pids) EXPECT_TRUE(alive(p));

  l->signal(SIGTERM);
  EXPECT_EQ(l->wait_exit(30s), 0) << l->output();
  for (pid_t p : pids) EXPECT_FALSE(alive(p)) << "pid " << p << " outlived the launcher";
  EXPECT_FALSE(port_open(redis_port)) << "redis-server still listening";
  std::vector<std::string> left;
  for (const auto& f : shm_files())
    if (!shm_before.count(f)) left.push_back(f);
  EXPECT_TRUE(left.empty()) << "shared-memory files left behind: " << left.size() << " e.g. " << (left.empty() ? "" : left[0]);
}

TEST_F(LauncherTest, SigintStopsCleanlyToo) {
  auto l = launch(data("health_restart.xml"));
  ASSERT_TRUE(l->wait_for_output("deployment 'health_restart' up", 30s)) << l->output();
  ASSERT_TRUE(l->wait_for_output("health: process up", 30s)) << l->output();
  const auto pids = started_pids(l->output());
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(30s), 0) << l->output();
  for (pid_t p : pids) EXPECT_FALSE(alive(p));
}

TEST_F(LauncherTest, InvalidDeploymentStartsNothingAndExitsTwo) {
  auto bad = sm::test::write_temp_file("bad.xml",
                                       "<deployment name=\"x\" domain=\"1\">\n  <process name=\"p\">\n"
                                       "    <component name=\"c\" type=\"no.Such\"/>\n  </process>\n</deployment>\n");
  const std::string status = sm::test::temp_dir() + "/invalid-status.json";
  auto l = launch(bad, {"--status", status});
  EXPECT_EQ(l->wait_exit(20s), 2);
  // the machine-readable account says the same, for run and the campaign
  auto st = sm::test::read_json_file(status);
  EXPECT_EQ(st.value("schema", ""), "spacemind.launch_status/1");
  EXPECT_EQ(st.value("state", ""), "stopped");
  EXPECT_EQ(st["ended_by"].value("kind", ""), "invalid") << st.dump();
  EXPECT_TRUE(st["children"].empty());
  EXPECT_NE(l->output().find("bad.xml:3: error: unknown component type 'no.Such'"), std::string::npos) << l->output();
  EXPECT_NE(l->output().find("nothing was started"), std::string::npos);
  EXPECT_EQ(l->output().find("started process"), std::string::npos);
}

// Waits for a heartbeat from `source` satisfying pred.
std::optional<sm::Heartbeat> await_heartbeat(sm::bus::Reader<sm::Heartbeat>& r, const std::string& source,
                                             std::chrono::milliseconds timeout, const std::function<bool(const sm::Heartbeat&)>& pred) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto hb = r.take_wait(200ms);
    if (hb && hb->header().source() == source && pred(*hb)) return hb;
  }
  return std::nullopt;
}

std::optional<sm::Event> await_event(sm::bus::Reader<sm::Event>& r, const std::set<std::string>& ids, const std::string& subject,
                                     std::chrono::milliseconds timeout) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto e = r.take_wait(100ms);
    if (e && ids.count(e->id()) && e->subject() == subject) return e;
  }
  return std::nullopt;
}

std::uint64_t counter_of(const sm::Heartbeat& hb, const std::string& name) {
  for (const auto& c : hb.counters())
    if (c.name() == name) return c.value();
  return 0;
}

class HealthRestartTest : public LauncherTest {
 protected:
  void SetUp() override {
    LauncherTest::SetUp();
    bus_ = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain_, "test-observer", ""});
    hb_ = std::make_unique<sm::bus::Reader<sm::Heartbeat>>(*bus_, sm::topics::kHeartbeat, sm::bus::QosPreset::Telemetry);
    ev_ = std::make_unique<sm::bus::Reader<sm::Event>>(*bus_, sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
    launcher_ = launch(data("health_restart.xml"));
    // health must have heard the camera before we harm it.
    ASSERT_TRUE(await_heartbeat(*hb_, "health", 30s, [](const auto& hb) { return counter_of(hb, "heartbeats_received") > 0; }))
        << launcher_->output();
    auto cam = await_heartbeat(*hb_, "camera", 10s, [](const auto& hb) { return hb.state() == sm::ComponentState::STATE_ACTIVE; });
    ASSERT_TRUE(cam) << launcher_->output();
    camera_pid_ = cam->pid();
    ASSERT_GT(camera_pid_, 0);
  }
  void TearDown() override {
    if (launcher_) {
      launcher_->signal(SIGTERM);
      EXPECT_EQ(launcher_->wait_exit(30s), 0) << launcher_->output();
    }
    hb_.reset();
    ev_.reset();
    bus_.reset();
    sm::clean_fastdds_shm();  // what this test's own observer participant leaves behind
  }
  std::unique_ptr<sm::bus::Participant> bus_;
  std::unique_ptr<sm::bus::Reader<sm::Heartbeat>> hb_;
  std::unique_ptr<sm::bus::Reader<sm::Event>> ev_;
  std::unique_ptr<sm::test::Subprocess> launcher_;
  long camera_pid_ = 0;
};

TEST_F(HealthRestartTest, KillNineIsReportedByHealthWithinThreeSecondsAndTheProcessIsRestarted) {
  while (ev_->take()) {}
  const auto killed_at = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(static_cast<pid_t>(camera_pid_), SIGKILL), 0);
  // Health sees the old instance go (silent, or replaced by a new pid when the restart is quicker).
  auto e = await_event(*ev_, {"component_silent", "component_restarted"}, "camera", 5s);
  const auto reported_after = std::chrono::steady_clock::now() - killed_at;
  ASSERT_TRUE(e.has_value()) << launcher_->output();
  EXPECT_LT(reported_after, 3s) << "health took " << std::chrono::duration<double>(reported_after).count() << " s";
  if (e->id() == "component_restarted")
    EXPECT_NE(e->message().find("pid " + std::to_string(camera_pid_)), std::string::npos) << e->message();
  auto fresh = await_heartbeat(*hb_, "camera", 15s,
                               [&](const auto& hb) { return hb.pid() != camera_pid_ && hb.state() == sm::ComponentState::STATE_ACTIVE; });
  ASSERT_TRUE(fresh) << "camera was not restarted:\n" << launcher_->output();
  EXPECT_TRUE(launcher_->wait_for_output("restarting (1/3)", 5s)) << launcher_->output();
}

TEST_F(HealthRestartTest, HungProcessIsReportedSilentAndTheLauncherRestartsIt) {
  while (ev_->take()) {}
  const auto stopped_at = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(static_cast<pid_t>(camera_pid_), SIGSTOP), 0);  // alive but silent: only health can tell
  auto e = await_event(*ev_, {"component_silent"}, "camera", 6s);
  const auto reported_after = std::chrono::steady_clock::now() - stopped_at;
  ASSERT_TRUE(e.has_value()) << launcher_->output();
  EXPECT_LT(reported_after, 3s);
  EXPECT_EQ(e->subject_pid(), camera_pid_);
  EXPECT_EQ(e->process(), "sensors");
  auto fresh = await_heartbeat(*hb_, "camera", 15s, [&](const auto& hb) { return hb.pid() != camera_pid_; });
  ASSERT_TRUE(fresh) << "hung camera was not replaced:\n" << launcher_->output();
  EXPECT_FALSE(alive(static_cast<pid_t>(camera_pid_))) << "the hung process was left running";
  EXPECT_TRUE(launcher_->wait_for_output("health reports camera silent", 5s)) << launcher_->output();
}

// A process that hangs before its first heartbeat (the camera's start never ends): health reports
// the component never heard after its grace, and again while it stays unheard; the launcher kills
// the instance by the process's restart policy (on-failure, once), then gives up and names why.
// Before, health's report was only an event: the hung process was never restarted.
TEST_F(LauncherTest, AProcessHealthNeverHeardIsRestartedByItsPolicyThenTheDeploymentEnds) {
  sm::bus::Participant bus({domain_, "observer", ""});
  sm::bus::Reader<sm::Event> ev(bus, sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
  const std::string status = sm::test::temp_dir() + "/never-heard-status.json";
  auto l = launch(data("health_never_heard.xml"), {"--status", status});
  auto e = await_event(ev, {"component_missing"}, "camera", 30s);
  ASSERT_TRUE(e.has_value()) << l->output();
  EXPECT_TRUE(l->wait_for_output("health has never heard camera of process sensors", 15s)) << l->output();
  EXPECT_TRUE(l->wait_for_output("restarting (1/1)", 10s)) << l->output();
  // the second instance hangs too: reported again, killed again, and the restart limit ends it
  EXPECT_EQ(l->wait_exit(60s), 1) << l->output();
  auto st = sm::test::read_json_file(status);
  ASSERT_TRUE(st["ended_by"].is_object()) << st.dump();
  EXPECT_EQ(st["ended_by"].value("kind", ""), "process_failed");
  EXPECT_EQ(st["ended_by"].value("name", ""), "sensors");
  EXPECT_EQ(st["ended_by"].value("why", ""), "restart limit reached");
  bool seen = false;
  for (const auto& c : st["children"]) {
    if (c.value("name", "") != "sensors") continue;
    seen = true;
    EXPECT_EQ(c.value("killed_for", ""), "never heard: camera") << c.dump();
    EXPECT_EQ(c.value("restarts", 0), 1) << c.dump();
    EXPECT_EQ(c.value("last_exit", ""), "killed by signal 9 (Killed)") << c.dump();
  }
  EXPECT_TRUE(seen) << st.dump();
}

// A deployment with hosts runs one host's part per launcher: without --host, or with a wrong one,
// nothing starts and the message says what to give; validate shows which part runs where.
TEST_F(LauncherTest, ADeploymentWithHostsNeedsTheHostItsLauncherRuns) {
  auto none = launch(data("two_hosts.xml"));
  EXPECT_EQ(none->wait_exit(30s), 2) << none->output();
  EXPECT_NE(none->output().find("two_hosts spans hosts flight, io: give --host NAME"), std::string::npos) << none->output();
  auto typo = launch(data("two_hosts.xml"), {"--host", "flihgt"});
  EXPECT_EQ(typo->wait_exit(30s), 2) << typo->output();
  EXPECT_NE(typo->output().find("--host flihgt: no such host"), std::string::npos) << typo->output();
  EXPECT_NE(typo->output().find("did you mean flight?"), std::string::npos) << typo->output();
  auto single = launch(data("health_restart.xml"), {"--host", "flight"});
  EXPECT_EQ(single->wait_exit(30s), 2) << single->output();
  EXPECT_NE(single->output().find("declares no <host>"), std::string::npos) << single->output();
  sm::test::Subprocess validate({sm::test::spacemind_exe(), "validate", data("two_hosts.xml")});
  EXPECT_EQ(validate.wait_exit(30s), 0) << validate.output();
  EXPECT_NE(validate.output().find("io (10.77.0.2): processes sensors"), std::string::npos) << validate.output();
  EXPECT_NE(validate.output().find("flight (10.77.0.1): processes health"), std::string::npos) << validate.output();
}

// The launcher's Redis takes its password from an environment variable: it is in no process's
// command line and no log line; Redis refuses a client without it and answers one with it.
TEST_F(LauncherTest, ARedisPasswordIsInNoCommandLineAndNoLogAndRedisRequiresIt) {
  const std::string secret = "pw-" + std::to_string(::getpid()) + "-s3cr\"t";
  const std::string status = sm::test::temp_dir() + "/redis-password-status.json";
  sm::test::Subprocess l(
      {sm::test::spacemind_exe(), "launch", data("redis_password.xml"), "--domain", std::to_string(domain_), "--status", status},
      {{"SM_TEST_REDIS_PASSWORD", secret}});
  ASSERT_TRUE(l.wait_for_output("sensors: process up", 60s)) << l.output();
  std::smatch m;
  const std::string out = l.output();
  ASSERT_TRUE(std::regex_search(out, m, std::regex("service redis ready on 127\\.0\\.0\\.1:(\\d+)"))) << out;
  const int port = std::stoi(m[1]);
  long redis_pid = 0;
  const auto st = sm::test::read_json_file(status);
  for (const auto& c : st["children"])
    if (c.value("name", "") == "redis") redis_pid = c.value("pid", 0L);
  ASSERT_GT(redis_pid, 0) << st.dump();
  // no command line of the deployment holds the secret
  for (pid_t pid : started_pids(out)) {
    const std::string cmdline = sm::test::read_file("/proc/" + std::to_string(pid) + "/cmdline");
    EXPECT_EQ(cmdline.find(secret), std::string::npos) << "pid " << pid;
  }
  auto ask = [&](const std::string& request) {
    int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<uint16_t>(port));
    std::string got;
    timeval tv{5, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::send(fd, request.data(), request.size(), 0) > 0) {
      char buf[256];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n > 0) got.assign(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    return got;
  };
  EXPECT_EQ(ask("PING\r\n").rfind("-NOAUTH", 0), 0u) << "Redis answered a client without the password";
  const std::string auth = "*2\r\n$4\r\nAUTH\r\n$" + std::to_string(secret.size()) + "\r\n" + secret + "\r\n";
  EXPECT_EQ(ask(auth).rfind("+OK", 0), 0u) << "Redis refused the password";
  l.signal(SIGINT);
  EXPECT_EQ(l.wait_exit(30s), 0) << l.output();
  EXPECT_EQ(l.output().find(secret), std::string::npos) << "the password reached the launcher's log";
}

// Without the variable it names, the Redis service does not start, and says which variable.
TEST_F(LauncherTest, ARedisWhosePasswordVariableIsMissingDoesNotStart) {
  sm::test::Subprocess l({sm::test::spacemind_exe(), "launch", data("redis_password.xml"), "--domain", std::to_string(domain_)},
                         {{"SM_TEST_REDIS_PASSWORD", ""}});
  EXPECT_EQ(l.wait_exit(30s), 1) << l.output();
  EXPECT_NE(l.output().find("the environment variable SM_TEST_REDIS_PASSWORD (the Redis password) is not set"), std::string::npos)
      << l.output();
}

TEST_F(LauncherTest, RequiredProcessFailingWithoutRestartStopsEverythingNonZero) {
  sm::bus::Participant bus({domain_, "observer", ""});
  sm::bus::Reader<sm::Heartbeat> hb(bus, sm::topics::kHeartbeat, sm::bus::QosPreset::Telemetry);
  const std::string status = sm::test::temp_dir() + "/required-status.json";
  auto l = launch(data("required_never.xml"), {"--status", status});
  auto cam = await_heartbeat(hb, "camera", 30s, [](const auto&) { return true; });
  ASSERT_TRUE(cam) << l->output();
  const auto pids = started_pids(l->output());
  auto running = sm::test::read_json_file(status);
  EXPECT_EQ(running.value("state", ""), "running") << running.dump();
  ASSERT_EQ(::kill(static_cast<pid_t>(cam->pid()), SIGKILL), 0);
  EXPECT_EQ(l->wait_exit(30s), 1) << l->output();
  EXPECT_NE(l->output().find("required process sensors failed (killed by signal 9"), std::string::npos) << l->output();
  for (pid_t p : pids) EXPECT_FALSE(alive(p));
  // what spacemind run reads instead of the log text: who ended the deployment, and how
  auto st = sm::test::read_json_file(status);
  EXPECT_EQ(st.value("state", ""), "stopped");
  ASSERT_TRUE(st["ended_by"].is_object()) << st.dump();
  EXPECT_EQ(st["ended_by"].value("kind", ""), "process_failed");
  EXPECT_EQ(st["ended_by"].value("name", ""), "sensors");
  EXPECT_EQ(st["ended_by"].value("detail", ""), "killed by signal 9 (Killed)");
  EXPECT_EQ(st["ended_by"].value("why", ""), "restart policy is never");
  bool seen = false;
  for (const auto& c : st["children"])
    if (c.value("name", "") == "sensors") {
      seen = true;
      EXPECT_EQ(c.value("state", ""), "failed");
      EXPECT_EQ(c.value("exits", 0), 1);
      EXPECT_EQ(c.value("pid", 0L), static_cast<long>(cam->pid()));
    }
  EXPECT_TRUE(seen) << st.dump();
}

TEST_F(LauncherTest, SimDeploymentDeliversSimulatorFramesThroughTheGatewayToDds) {
  const auto shm_before = shm_files();
  auto l = launch(sm::test::source_dir() + "/deployment/sim.xml");
  EXPECT_TRUE(l->wait_for_output("sensor_log: image capture_", 30s)) << l->output();
  EXPECT_TRUE(l->wait_for_output("sensor_log: lidar ", 10s)) << l->output();
  EXPECT_TRUE(l->wait_for_output("sensor_log: truth: distance 10.00 m", 10s)) << l->output();
  const auto pids = started_pids(l->output());
  EXPECT_EQ(pids.size(), 5u) << "redis, sim, 3 processes";
  l->signal(SIGTERM);
  EXPECT_EQ(l->wait_exit(30s), 0) << l->output();
  for (pid_t p : pids) EXPECT_FALSE(alive(p));
  for (const auto& f : shm_files()) EXPECT_TRUE(shm_before.count(f)) << "left behind: " << f;
}

TEST_F(LauncherTest, CycloneGroundListenerReceivesFastDdsHeartbeats) {
  auto l = launch(data("health_restart.xml"));
  ASSERT_TRUE(l->wait_for_output("deployment 'health_restart' up", 30s)) << l->output();
  sm::test::Subprocess listener(
      {sm::test::ground_listen_exe(), "--domain", std::to_string(domain_), "--count", "3", "--source", "camera", "--timeout", "20"});
  EXPECT_EQ(listener.wait_exit(30s), 0) << listener.output();
  const std::string out = listener.output();
  EXPECT_NE(out.find("heartbeat source=camera type=demo.FramePublisher process=sensors"), std::string::npos) << out;
  EXPECT_NE(out.find("state=ACTIVE"), std::string::npos) << out;
  l->signal(SIGTERM);
  EXPECT_EQ(l->wait_exit(30s), 0);
}

}  // namespace

// Every program the build makes (each file of build/bin, so a new one is covered when it is added)
// and every subcommand of spacemind (as `spacemind help` lists them) answers --help with its usage
// on stdout and exit 0, and starts nothing.
TEST(Programs, EveryProgramAndSubcommandAnswersHelpWithExitZero) {
  const std::string bin = sm::test::binary_dir() + "/bin/";
  std::vector<std::vector<std::string>> calls;
  for (const auto& e : std::filesystem::directory_iterator(bin))
    if (e.is_regular_file() && ::access(e.path().c_str(), X_OK) == 0) calls.push_back({e.path().string(), "--help"});
  ASSERT_GE(calls.size(), 10u) << "the programs in " << bin;
  sm::test::Subprocess help({bin + "spacemind", "help"});
  ASSERT_EQ(help.wait_exit(20s), 0) << help.output();
  std::istringstream lines(help.output());
  std::size_t subcommands = 0;
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("  ", 0) == 0 && line.size() > 2 && line[2] != ' ') {
      const std::string sub = line.substr(2, line.find(' ', 2) - 2);
      calls.push_back({bin + "spacemind", sub, "--help"});
      calls.push_back({bin + "spacemind", "help", sub});
      ++subcommands;
    }
  EXPECT_GE(subcommands, 11u) << help.output();
  calls.push_back({bin + "sm-ground", "help"});
  for (const auto& argv : calls) {
    std::string line;
    for (const auto& a : argv) line += a + " ";
    sm::test::Subprocess p(argv);
    EXPECT_EQ(p.wait_exit(20s), 0) << line << "\n" << p.output();
    EXPECT_NE(p.output().find("usage"), std::string::npos) << line << "\n" << p.output();
  }
}

// Every program and subcommand refuses a misspelt option, with the usage and "did you mean", and
// starts nothing (`spacemind run --satelite IBEX` used to fly CAPSTONE).
TEST(Programs, EveryProgramRefusesAMisspeltOptionWithDidYouMean) {
  const std::string bin = sm::test::binary_dir() + "/bin/";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"spacemind", "run", "--satelite", "IBEX"}, "--satellite"},
      {{"spacemind", "launch", "--domian", "3", "x.xml"}, "--domain"},
      {{"spacemind", "mcp", "--htp", "8050"}, "--http"},
      {{"spacemind", "prompt", "--tsk", "x"}, "--task"},
      {{"spacemind", "components", "--markdwn"}, "--markdown"},
      {{"spacemind", "command", "--targt", "x"}, "--target"},
      {{"sm-sim", "--satelite", "IBEX"}, "--satellite"},
      {{"sm-vlm-standin", "--prot", "0"}, "--port"},
      {{"sm-vlm-standin", "--faults", "servr_error=1"}, "server_error"},
      {{"sm-ground-listen", "--domian", "3"}, "--domain"},
      {{"sm-sim-drive", "--redis-prot", "1", "move", "1", "0", "0"}, "--redis-port"},
      {{"tools_bench", "--cals", "3"}, "--calls"},
      {{"sim_bench", "--frame", "3"}, "--frames"},
  };
  for (const auto& [args, suggestion] : cases) {
    std::vector<std::string> argv = args;
    argv[0] = bin + argv[0];
    sm::test::Subprocess p(argv);
    const int rc = p.wait_exit(20s);
    std::string line;
    for (const auto& a : args) line += a + " ";
    EXPECT_EQ(rc, 64) << line << "\n" << p.output();
    EXPECT_NE(p.output().find("did you mean " + suggestion), std::string::npos) << line << "\n" << p.output();
    EXPECT_NE(p.output().find("usage"), std::string::npos) << line << "\n" << p.output();
  }
}

// ------------------------------------------------------------------ tools that come and go
// Fast DDS 2.9's shared-memory listener spins forever on a message whose sender's segment is gone
// (it reads a message before popping it; fixed upstream after 2.9). Short-lived tools (`spacemind
// command`, the console's commands) send their discovery announcements and exit: where discovery
// ran over shared memory, a slower listener then went deaf to discovery for good, and the next
// tools found "no component answers commands" (1 to 9 in 160 concurrent commands before the fix).
// The loopback profile keeps discovery on UDP 127.0.0.1; shared memory carries the user data.

// Shared-memory ports of this domain that a participant opened: {metatraffic, user data}.
static std::pair<int, int> shm_ports_of_domain(int domain) {
  const int base = 7400 + 250 * domain;
  int meta = 0, user = 0;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (!std::regex_match(name, m, std::regex("fastrtps_port(\\d+)"))) continue;
    const int port = std::stoi(m[1]);
    if (port < base || port >= base + 250) continue;
    ((port - base) % 2 == 0 ? meta : user) += 1;  // the well-known ports: metatraffic even, user data odd
  }
  return {meta, user};
}

TEST(ToolParticipants, DiscoveryNeverGoesThroughSharedMemoryButUserDataDoes) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  ASSERT_EQ(shm_ports_of_domain(domain), std::make_pair(0, 0)) << "a fresh domain";
  sm::bus::Participant p({domain, "probe", ""});  // a tool's participant: the middleware picks its id
  const auto [meta, user] = shm_ports_of_domain(domain);
  EXPECT_EQ(meta, 0) << "a shared-memory discovery port was opened";
  EXPECT_GE(user, 1) << "user data still goes through shared memory";
}

TEST(ToolParticipants, ConcurrentCommandsAreAllAnswered) {
  sm::test::use_loopback_transport();
  const int domain = sm::test::unique_domain();
  const std::string file =
      sm::test::write_temp_file("tools-come-and-go.xml",
                                "<deployment name=\"k\" domain=\"1\">\n  <process name=\"p\">\n"
                                "    <component name=\"knowledge\" type=\"knowledge.Knowledge\"/>\n  </process>\n</deployment>\n");
  sm::test::Subprocess launch({sm::test::spacemind_exe(), "launch", file, "--domain", std::to_string(domain)});
  ASSERT_TRUE(launch.wait_for_output("p: process up", 60s)) << launch.output();
  int answered = 0, asked = 0;
  std::string failures;
  for (int round = 0; round < 10; ++round) {  // 8 tools at a time, each exiting as the next start
    std::vector<std::unique_ptr<sm::test::Subprocess>> cmds;
    for (int i = 0; i < 8; ++i) {
      cmds.push_back(std::make_unique<sm::test::Subprocess>(
          std::vector<std::string>{sm::test::spacemind_exe(), "command", "--domain", std::to_string(domain), "--target", "knowledge",
                                   "--name", "set_param", "--args", R"({"name":"satellite","value":"IBEX"})", "--timeout", "15"}));
    }
    for (auto& c : cmds) {
      ++asked;
      if (c->wait_exit(40s) == 0 && c->output().find("ACCEPTED") != std::string::npos)
        ++answered;
      else if (failures.size() < 4000)
        failures += c->output().substr(0, 400) + "\n";
    }
  }
  EXPECT_EQ(answered, asked) << failures;
  launch.signal(SIGINT);
  EXPECT_EQ(launch.wait_exit(30s), 0) << launch.output();
}
