#include "support/netns.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <sstream>
#include <thread>

#include "support/test_support.hpp"

namespace sm::test {

using namespace std::chrono_literals;

namespace {
// iproute2's ip (the children are started without a PATH search)
std::string ip_exe() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"})
    if (::access(p, X_OK) == 0) return p;
  return "ip";
}
}  // namespace

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

bool NetnsLab::ip(const std::vector<std::string>& args, std::string* out) {
  std::vector<std::string> argv{ip_exe()};
  argv.insert(argv.end(), args.begin(), args.end());
  Subprocess p(argv);
  const int rc = p.wait_exit(20s);
  if (out) *out = p.output();
  if (rc != 0 && why_not_.empty()) {
    std::string cmd;
    for (const auto& a : argv) cmd += a + " ";
    why_not_ = cmd + "failed (rc " + std::to_string(rc) + "): " + p.output();
  }
  return rc == 0;
}

NetnsLab::NetnsLab(std::vector<Host> hosts) : hosts_(std::move(hosts)) {
  const std::string pid = std::to_string(::getpid());
  prefix_ = "smt" + pid + "-";
  switch_ns_ = prefix_ + "sw";
  if (::geteuid() != 0) {
    why_not_ = "network namespaces need root (CAP_SYS_ADMIN, CAP_NET_ADMIN); this test runs as uid " + std::to_string(::geteuid());
    return;
  }
  // what a killed run of this helper left: namespaces smt<PID>-* of a process that is gone
  std::string list;
  if (!ip({"netns", "list"}, &list)) return;
  std::istringstream in(list);
  for (std::string line; std::getline(in, line);) {
    const std::string name = line.substr(0, line.find(' '));
    if (name.rfind("smt", 0) != 0 || name.find('-') == std::string::npos) continue;
    const long owner = std::atol(name.substr(3, name.find('-') - 3).c_str());
    if (owner > 0 && owner != ::getpid() && ::kill(static_cast<pid_t>(owner), 0) != 0) ip({"netns", "del", name});
  }
  why_not_.clear();
  if (!ip({"netns", "add", switch_ns_}) || !ip({"-n", switch_ns_, "link", "add", "br0", "type", "bridge"}) ||
      !ip({"-n", switch_ns_, "link", "set", "br0", "type", "bridge", "mcast_snooping", "0"}) ||
      !ip({"-n", switch_ns_, "link", "set", "br0", "up"}))
    return;
  int i = 0;
  for (const auto& h : hosts_) {
    const std::string tag = std::to_string(::getpid() % 100000) + "x" + std::to_string(i++);
    const std::string sw_end = "smv" + tag, host_end = "sme" + tag;  // at most 15 characters
    if (!ip({"netns", "add", ns(h.name)}) || !ip({"link", "add", sw_end, "type", "veth", "peer", "name", host_end}) ||
        !ip({"link", "set", sw_end, "netns", switch_ns_}) || !ip({"link", "set", host_end, "netns", ns(h.name)}) ||
        !ip({"-n", switch_ns_, "link", "set", sw_end, "master", "br0", "up"}) ||
        !ip({"-n", ns(h.name), "link", "set", host_end, "name", "eth0"}) ||
        !ip({"-n", ns(h.name), "addr", "add", h.address + "/24", "dev", "eth0"}) || !ip({"-n", ns(h.name), "link", "set", "eth0", "up"}) ||
        !ip({"-n", ns(h.name), "link", "set", "lo", "up"}))
      return;
    // multicast (DDS discovery where a deployment asks for it) leaves through eth0 (best effort)
    Subprocess({ip_exe(), "-n", ns(h.name), "route", "add", "224.0.0.0/4", "dev", "eth0"}).wait_exit(10s);
    switch_port_[h.name] = sw_end;
  }
}

NetnsLab::~NetnsLab() {
  for (const auto& h : hosts_) {
    std::string pids;
    Subprocess p({ip_exe(), "netns", "pids", ns(h.name)});
    p.wait_exit(10s);
    std::istringstream in(p.output());
    for (long pid; in >> pid;) ::kill(static_cast<pid_t>(pid), SIGKILL);
  }
  for (const auto& h : hosts_) Subprocess({ip_exe(), "netns", "del", ns(h.name)}).wait_exit(10s);
  Subprocess({ip_exe(), "netns", "del", switch_ns_}).wait_exit(10s);
}

std::vector<std::string> NetnsLab::exec(const std::string& host) const { return {ip_exe(), "netns", "exec", ns(host)}; }

bool NetnsLab::set_link(const std::string& host, bool up) {
  auto it = switch_port_.find(host);
  return it != switch_port_.end() && ip({"-n", switch_ns_, "link", "set", it->second, up ? "up" : "down"});
}

bool NetnsLab::run_in(const std::string& host, const std::function<void()>& fn) const {
  const std::string path = "/run/netns/" + ns(host);
  bool entered = false;
  std::thread t([&] {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    entered = fd >= 0 && ::setns(fd, CLONE_NEWNET) == 0;
    if (fd >= 0) ::close(fd);
    if (entered) fn();
  });
  t.join();
  return entered;
}

}  // namespace sm::test
