// The launcher's parts, private to cli/src/launch: the Launcher class, its children and outputs,
// and the helpers its files share. launcher.cpp: the run (start, supervise, stop); launch_start.cpp:
// starting services and processes; launch_watch.cpp: their output, exits, restarts, events and the
// status file.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "deployment.hpp"
#include "launch_status.hpp"
#include "launcher.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/logger.hpp"
#include "spacemind/core/types.hpp"

namespace sm::launch_impl {

using Clock = std::chrono::steady_clock;

extern int g_signal_pipe[2];  // the signal handler writes the signal's number; the loop reads it
void on_signal(int sig);
int free_loopback_port();
// One TCP probe on loopback; with redis_ping, also requires a Redis "+PONG" (after AUTH with password).
bool probe_port(int port, bool redis_ping, const std::string& password = "");
// An ICMP echo to an IPv4 address: the round trip in ms, or nullopt (no reply in time; *no_socket
// when this process may not send ICMP at all).
std::optional<double> icmp_echo_ms(const std::string& address, int timeout_ms, bool* no_socket);

struct Child {
  std::string name;
  bool service = false;
  const ProcessDecl* decl = nullptr;
  const ServiceDecl* sdecl = nullptr;
  std::vector<std::string> argv;
  std::vector<std::string> env;
  pid_t pid = -1;
  int restarts = 0;
  bool finished = false;  // exited and will not be restarted
  bool restart_pending = false;
  Clock::time_point restart_at;
  Clock::time_point started_at;
};

struct Output {
  std::string prefix;
  int fd;
  std::string buffer;
};

class Launcher {
 public:
  explicit Launcher(const LaunchOptions& o) : opt_(o), log_("launcher") {}

  int run();

 private:
  void install_signals();
  std::string make_run_dir();
  // The children's environment; role: the DDS Security identity the child joins with.
  std::vector<std::string> base_env(const std::map<std::string, std::string>& extra, const std::string& role);

  // fork + exec with stdout/stderr into a pipe whose lines we forward. Only async-signal-safe calls
  // happen in the child.
  bool spawn(Child& c);
  std::string bin_dir() const { return std::filesystem::path(opt_.self_exe).parent_path().string(); }

  std::string find_program(const std::string& prog);
  bool start_services();
  bool wait_ready(Child& c, int port);
  void prepare_processes();
  static double health_param_s(const Deployment& d, const std::map<std::string, std::string>& vars, const std::string& param);
  static std::string describe_status(int status);
  void on_event(const ::sm::Event& e);
  void pump_output(int timeout_ms);
  static void emit_line(const std::string& line);
  Child* find_by_pid(pid_t pid);

  // Returns true when the deployment must stop, with *rc set.
  bool reap(int* rc);
  void handle_silent_reports();
  // ---------------------------------------------------------------- hosts (launch_hosts.cpp)
  bool select_host(std::string* error);          // --host against the deployment's <host> map
  bool write_host_profiles(std::string* error);  // the transport towards the other hosts
  void check_peers();                            // echo the other hosts that have not answered yet
  bool local(const std::string& host) const { return opt_.host.empty() || host == opt_.host; }
  // The process instance health reports (silent: its pid; never heard: the process holding the component).
  Child* reported_process(const ::sm::Event& e);
  int supervise();
  void terminate(std::vector<Child>& group, const char* what);
  void shutdown();

  // ---------------------------------------------------------------- the status file (launch_status.hpp)
  LaunchChildStatus& child_status(const Child& c);
  void exited(const Child& c, int status, const char* state);
  // The first end is the one that counts (a signal during a failure's shutdown does not replace it).
  void end(LaunchEnd e, const char* state = nullptr);
  void publish_status();
  LaunchOptions opt_;
  Logger log_;
  Deployment d_;
  TransportFiles transport_;
  std::string run_dir_;
  std::map<std::string, int> ports_;
  std::vector<Child> services_;
  std::vector<Child> processes_;
  std::vector<Output> outputs_;
  std::unique_ptr<bus::Participant> participant_;
  std::unique_ptr<bus::Reader<::sm::Event>> events_;
  std::unique_ptr<bus::Reader<::sm::Heartbeat>> heartbeats_;
  std::map<std::string, std::pair<long, Clock::time_point>> heard_;  // component -> (pid, when this host last heard it)
  double silent_after_s_ = 2.5;                                      // health's timeout_s
  Clock::time_point last_peer_check_{};
  std::mutex mu_;
  std::deque<::sm::Event> silent_reports_;  // health's component_silent and component_missing
  // health's startup_grace_s: an instance younger than this is not killed for never being heard
  double missing_grace_s_ = 10;
  // Processes get participant ids 16..63; tools, tests and the launcher itself take the free ids
  // below 16 automatically. The loopback profiles discover ids 0..63.
  static constexpr int kFirstProcessParticipantId = 16;
  static constexpr int kProcessParticipantSlots = 48;
  int next_participant_slot_ = 0;
  int stop_signal_ = 0;
  bool stopping_ = false;
  LaunchStatus status_;
  bool status_warned_ = false;
  std::pair<std::string, std::string> start_failure_;
  std::map<std::string, std::string> service_passwords_;  // redis-server services with requirepass: the secret, for the ready probe  // the
                                                          // service that did not start, and why
};

}  // namespace sm::launch_impl
