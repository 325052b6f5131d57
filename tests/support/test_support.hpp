// Shared helpers for the tests: a unique DDS domain per test process, child processes whose output
// can be awaited, temp files, and paths of the programs under test.
#pragma once

#include <signal.h>
#include <sys/types.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::test {

// A DDS domain id no other running test process holds (flock on /tmp/spacemind-test-domain-<id>).
int unique_domain();

// Points the bus and Cyclone at the shipped loopback profiles (call once, before any participant).
void use_loopback_transport();

std::string profiles_dir();
std::string source_dir();
std::string spacemind_exe();
std::string ground_listen_exe();
std::string bus_echo_exe();
std::string binary_dir();  // the build folder
std::string cmake_exe();   // the cmake that configured it

// The test process's own temp folder (made once, under the system's temp folder).
std::string temp_dir();
// Writes text to a fresh file in that folder; returns its path.
std::string write_temp_file(const std::string& name, const std::string& text);
// A whole file ("" when it cannot be read).
std::string read_file(const std::string& path);
// A JSON file as a value (null when it cannot be read or is not JSON).
nlohmann::json read_json_file(const std::string& path);

class Subprocess;

// A real redis-server on a free loopback port, stopped with the object. restart() keeps the port.
class RedisServer {
 public:
  RedisServer();
  ~RedisServer();
  int port() const { return port_; }
  void stop();
  void start();

 private:
  int port_ = 0;
  std::unique_ptr<Subprocess> proc_;
};

int free_loopback_port();
// Whether the file appears within the timeout (checked every 50 ms: another process writes it).
bool wait_for_file(const std::string& path, std::chrono::milliseconds timeout);
std::string sim_exe();
// An MCP initialize request (JSON-RPC id 1, protocol 2025-11-25, client "t" 1), as a body to POST.
std::string mcp_initialize_body();

class Subprocess {
 public:
  // cwd: the child's working directory (empty: the test's).
  Subprocess(std::vector<std::string> argv, std::map<std::string, std::string> extra_env = {}, bool with_stdin = false,
             const std::string& cwd = "");
  ~Subprocess();
  pid_t pid() const { return pid_; }
  // Waits until the combined stdout/stderr contains text. False on timeout or exit without it.
  bool wait_for_output(const std::string& text, std::chrono::milliseconds timeout);
  std::string output() const;
  // Waits until pred(output) holds. False on timeout or exit without it.
  bool wait_until(const std::function<bool(const std::string&)>& pred, std::chrono::milliseconds timeout);
  void signal(int sig);
  // Waits for exit; returns the exit code (128+signal when killed), or -1 on timeout.
  int wait_exit(std::chrono::milliseconds timeout);
  bool running();
  // Writes to the child's standard input (open when constructed with with_stdin).
  bool write_stdin(const std::string& text);
  void close_stdin();

 private:
  int stdin_fd_ = -1;
  void read_loop(int fd);
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::string out_;
  bool eof_ = false;
  std::thread reader_;
};

// One episode under `spacemind run` in a fresh folder of the test's temp folder, read back through
// the episode record (libs/record): "run an episode -> its folder". A run that has not ended within
// limit is interrupted (SIGINT) and its rc is -1.
struct FlownEpisode {
  int rc = -1;
  std::string out;                    // what spacemind run printed
  std::filesystem::path dir;          // the episode folder
  nlohmann::json summary;             // summary.json as written (null when there is none)
  std::vector<nlohmann::json> steps;  // steps.jsonl, in order
  std::string why() const;            // the output and launch.log's tail, for a failing assertion
};
FlownEpisode run_episode(const std::vector<std::string>& args, std::chrono::seconds limit = std::chrono::seconds(120), int domain = -1);

}  // namespace sm::test
