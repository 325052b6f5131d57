// Test hosts as Linux network namespaces: each host a namespace with one interface (eth0, its
// address on 10.77.0.0/24) cabled by a veth pair to a bridge in a switch namespace of its own, so
// the hosts of two tests never meet. Created by the test and removed with the object (and any
// namespace a crashed run of this helper left behind is removed first). Needs root (CAP_SYS_ADMIN
// and CAP_NET_ADMIN) and iproute2; `available()` says why not otherwise.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace sm::test {

class NetnsLab {
 public:
  struct Host {
    std::string name;     // flight, io, ground, intruder
    std::string address;  // 10.77.0.x
  };
  explicit NetnsLab(std::vector<Host> hosts);
  ~NetnsLab();
  NetnsLab(const NetnsLab&) = delete;

  bool available() const { return why_not_.empty(); }
  const std::string& why_not() const { return why_not_; }

  // argv prefix that runs a program inside the host's namespace
  std::vector<std::string> exec(const std::string& host) const;
  // The host's cable to the switch taken down or up again (the host keeps its address).
  bool set_link(const std::string& host, bool up);
  // Runs fn on a thread of this process that has entered the host's network namespace (sockets it
  // opens are the host's), and waits for it. False when the thread could not enter it (fn not run).
  bool run_in(const std::string& host, const std::function<void()>& fn) const;
  std::string ns(const std::string& host) const { return prefix_ + host; }

 private:
  bool ip(const std::vector<std::string>& args, std::string* out = nullptr);
  std::vector<Host> hosts_;
  std::string prefix_, switch_ns_;
  std::map<std::string, std::string> switch_port_;  // host -> its veth end on the switch
  std::string why_not_;
};

// The test runs where it can build namespaces; elsewhere it skips, except in CI (CI=true), where a
// missing capability is a failure.
bool in_ci();

}  // namespace sm::test
