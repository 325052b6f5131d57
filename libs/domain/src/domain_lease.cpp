#include "spacemind/domain/domain_lease.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>

namespace sm::domain {

std::string DomainLease::lock_dir() {
  const char* d = std::getenv("SPACEMIND_LOCK_DIR");
  return d && *d ? d : "/tmp";
}

std::optional<DomainLease> DomainLease::acquire(int lo, int hi) {
  for (int d = lo; d <= hi; ++d) {
    const std::string path = lock_dir() + "/spacemind-domain-" + std::to_string(d) + ".lock";
    int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return DomainLease(d, fd);
    ::close(fd);
  }
  return std::nullopt;
}

bool DomainLease::wait_free(int domain, double timeout_s) {
  const std::string path = lock_dir() + "/spacemind-domain-" + std::to_string(domain) + ".lock";
  const int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
  if (fd < 0) return true;  // no lock file can be held
  // flock has no timed form: try it until the deadline (no signals or timers of the process touched)
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  bool free = false;
  while (!(free = ::flock(fd, LOCK_EX | LOCK_NB) == 0) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ::close(fd);
  return free;
}

DomainLease::DomainLease(DomainLease&& o) noexcept : domain_(o.domain_), fd_(o.fd_) { o.fd_ = -1; }
DomainLease& DomainLease::operator=(DomainLease&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    domain_ = o.domain_;
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}
DomainLease::~DomainLease() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace sm::domain
