#include "test_support.hpp"

#include <atomic>

#include "spacemind/record/episode_record.hpp"

#include "spacemind/domain/domain_lease.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace sm::test {

int unique_domain() {
  // the allocator every deployment on this machine uses (held until this process exits)
  static auto lease = [] {
    auto l = sm::domain::DomainLease::acquire();
    if (!l) throw std::runtime_error("no free DDS domain id");
    return std::move(*l);
  }();
  return lease.domain();
}

std::string profiles_dir() { return SM_TEST_PROFILES_DIR; }
std::string binary_dir() { return SM_TEST_BINARY_DIR; }
std::string cmake_exe() { return SM_TEST_CMAKE; }
std::string source_dir() { return SM_TEST_SOURCE_DIR; }
std::string spacemind_exe() { return SM_TEST_SPACEMIND_EXE; }
std::string ground_listen_exe() { return SM_TEST_GROUND_LISTEN_EXE; }
std::string bus_echo_exe() { return SM_TEST_BUS_ECHO_EXE; }
std::string sim_exe() { return SM_TEST_SIM_EXE; }

int free_loopback_port() {
  int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  int port = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

std::string mcp_initialize_body() {
  return nlohmann::json{
      {"jsonrpc", "2.0"},
      {"id", 1},
      {"method", "initialize"},
      {"params",
       {{"protocolVersion", "2025-11-25"}, {"capabilities", nlohmann::json::object()}, {"clientInfo", {{"name", "t"}, {"version", "1"}}}}}}
      .dump();
}

bool wait_for_file(const std::string& path, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (std::filesystem::exists(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return std::filesystem::exists(path);
}

RedisServer::RedisServer() : port_(free_loopback_port()) { start(); }
RedisServer::~RedisServer() { stop(); }

void RedisServer::start() {
  proc_ =
      std::make_unique<Subprocess>(std::vector<std::string>{"/usr/bin/redis-server", "--bind", "127.0.0.1", "--port", std::to_string(port_),
                                                            "--save", "", "--appendonly", "no", "--daemonize", "no", "--dir", "/tmp"});
  if (!proc_->wait_for_output("Ready to accept connections", std::chrono::seconds(15)))
    throw std::runtime_error("redis-server did not start: " + proc_->output());
}

void RedisServer::stop() {
  if (!proc_) return;
  proc_->signal(SIGTERM);
  proc_->wait_exit(std::chrono::seconds(10));
  proc_.reset();
}

void use_loopback_transport() {
  ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", (profiles_dir() + "/fastdds_loopback.xml").c_str(), 1);
  ::setenv("CYCLONEDDS_URI", ("file://" + profiles_dir() + "/cyclonedds_loopback.xml").c_str(), 1);
}

std::string temp_dir() {
  static const std::string dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "spacemind-test-XXXXXX").string();
    std::vector<char> b(tmpl.begin(), tmpl.end());
    b.push_back('\0');
    if (!mkdtemp(b.data())) throw std::runtime_error("mkdtemp failed");
    return std::string(b.data());
  }();
  return dir;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

nlohmann::json read_json_file(const std::string& path) {
  const std::string text = read_file(path);
  auto j = nlohmann::json::parse(text, nullptr, false);
  return j.is_discarded() ? nlohmann::json() : j;
}

std::string write_temp_file(const std::string& name, const std::string& text) {
  std::string path = temp_dir() + "/" + name;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());  // "sub/file.xml" too
  std::ofstream(path) << text;
  return path;
}

Subprocess::Subprocess(std::vector<std::string> argv, std::map<std::string, std::string> extra_env, bool with_stdin,
                       const std::string& cwd) {
  int in_fds[2] = {-1, -1};
  if (with_stdin && ::pipe2(in_fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  if (with_stdin) ::signal(SIGPIPE, SIG_IGN);  // a child that exits must not kill the test through its stdin
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    if (!extra_env.count(kv.substr(0, kv.find('=')))) env.push_back(kv);
  }
  for (const auto& kv : extra_env) env.push_back(kv.first + "=" + kv.second);
  std::vector<char*> a, e;
  for (auto& s : argv) a.push_back(s.data());
  a.push_back(nullptr);
  for (auto& s : env) e.push_back(s.data());
  e.push_back(nullptr);
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  pid_t parent = ::getpid();
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(fds[1], STDOUT_FILENO);
    ::dup2(fds[1], STDERR_FILENO);
    if (with_stdin) ::dup2(in_fds[0], STDIN_FILENO);
    if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) ::_exit(126);
    ::execve(a[0], a.data(), e.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  if (with_stdin) {
    ::close(in_fds[0]);
    stdin_fd_ = in_fds[1];
  }
  reader_ = std::thread([this, fd = fds[0]] { read_loop(fd); });
}

bool Subprocess::write_stdin(const std::string& text) {
  std::size_t done = 0;
  while (stdin_fd_ >= 0 && done < text.size()) {
    ssize_t n = ::write(stdin_fd_, text.data() + done, text.size() - done);
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return stdin_fd_ >= 0;
}

void Subprocess::close_stdin() {
  if (stdin_fd_ >= 0) ::close(stdin_fd_);
  stdin_fd_ = -1;
}

Subprocess::~Subprocess() {
  close_stdin();
  if (running()) {
    signal(SIGKILL);
    wait_exit(std::chrono::seconds(5));
  }
  if (reader_.joinable()) reader_.join();
}

void Subprocess::read_loop(int fd) {
  char buf[4096];
  for (;;) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    std::lock_guard<std::mutex> l(mu_);
    out_.append(buf, static_cast<std::size_t>(n));
    cv_.notify_all();
  }
  ::close(fd);
  std::lock_guard<std::mutex> l(mu_);
  eof_ = true;
  cv_.notify_all();
}

bool Subprocess::wait_for_output(const std::string& text, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> l(mu_);
  return cv_.wait_for(l, timeout, [&] { return out_.find(text) != std::string::npos || eof_; }) && out_.find(text) != std::string::npos;
}

bool Subprocess::wait_until(const std::function<bool(const std::string&)>& pred, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> l(mu_);
  return cv_.wait_for(l, timeout, [&] { return pred(out_) || eof_; }) && pred(out_);
}

std::string Subprocess::output() const {
  std::lock_guard<std::mutex> l(mu_);
  return out_;
}

void Subprocess::signal(int sig) {
  if (pid_ > 0 && !exited_) ::kill(pid_, sig);
}

bool Subprocess::running() {
  if (exited_) return false;
  int st = 0;
  pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    exited_ = true;
    status_ = st;
    return false;
  }
  return true;
}

int Subprocess::wait_exit(std::chrono::milliseconds timeout) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (running()) {
    if (std::chrono::steady_clock::now() >= deadline) return -1;
    // Polling the child's state: waitpid has no timeout form.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // The child's last words may still be in the pipe: wait (bounded: a grandchild could keep it
  // open) until the reader has read to its end, so output() after wait_exit() has everything.
  {
    std::unique_lock<std::mutex> l(mu_);
    cv_.wait_for(l, std::chrono::seconds(5), [&] { return eof_; });
  }
  if (WIFEXITED(status_)) return WEXITSTATUS(status_);
  if (WIFSIGNALED(status_)) return 128 + WTERMSIG(status_);
  return -1;
}

FlownEpisode run_episode(const std::vector<std::string>& args, std::chrono::seconds limit, int domain) {
  static std::atomic<int> n{0};
  FlownEpisode e;
  e.dir = std::filesystem::path(write_temp_file("episodes/.keep", "")).parent_path() / ("ep" + std::to_string(++n));
  if (domain < 0) domain = unique_domain();
  std::vector<std::string> argv = {spacemind_exe(), "run", "--domain", std::to_string(domain), "--out", e.dir.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  Subprocess p(argv);
  e.rc = p.wait_exit(limit);
  e.out = p.output();
  if (e.rc == -1) {
    p.signal(SIGINT);
    p.wait_exit(std::chrono::seconds(40));
  }
  e.summary = read_json_file(sm::record::EpisodeFolder{e.dir}.summary().string());
  e.steps = sm::record::read_steps(e.dir).steps;
  return e;
}

std::string FlownEpisode::why() const {
  std::string tail = read_file(sm::record::EpisodeFolder{dir}.launch_log().string());
  if (tail.size() > 4000) tail = tail.substr(tail.size() - 4000);
  return out + "\n--- launch.log (tail) ---\n" + tail;
}

}  // namespace sm::test
