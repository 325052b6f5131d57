#include "spacemind/campaign/domain_lease.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdlib>

namespace sm::campaign {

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
  int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
  if (fd < 0) return true;  // no lock file can be held
  // a blocking flock, bounded by an interval timer's SIGALRM (the lock has no timed wait)
  struct sigaction sa {}, old {};
  sa.sa_handler = [](int) {};
  ::sigaction(SIGALRM, &sa, &old);
  itimerval t{}, old_t{};
  t.it_value.tv_sec = static_cast<time_t>(timeout_s);
  t.it_value.tv_usec = static_cast<suseconds_t>((timeout_s - static_cast<double>(t.it_value.tv_sec)) * 1e6);
  ::setitimer(ITIMER_REAL, &t, &old_t);
  const bool free = ::flock(fd, LOCK_EX) == 0;
  itimerval zero{};
  ::setitimer(ITIMER_REAL, &zero, nullptr);
  ::sigaction(SIGALRM, &old, nullptr);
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

}  // namespace sm::campaign
