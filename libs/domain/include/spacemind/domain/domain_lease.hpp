// DDS domain ids for deployments that run side by side on one machine: each holder takes a lock
// file (/tmp/spacemind-domain-<id>.lock, flock), so no two running deployments share a domain,
// whoever started them (tests, `spacemind run`, campaign jobs, Slurm array tasks on one node). The
// lock goes with its last holder: a killed process frees its domain, and children that inherit the
// descriptor keep it taken until they are gone too.
#pragma once

#include <optional>
#include <string>

namespace sm::domain {

class DomainLease {
 public:
  // The first free id in [lo, hi]; nullopt when all are taken.
  static std::optional<DomainLease> acquire(int lo = 20, int hi = 229);
  // Waits (up to timeout_s) until nobody holds this domain: a killed runner's episodes are still
  // shutting down while their processes hold it. True when it is free.
  static bool wait_free(int domain, double timeout_s);
  DomainLease(DomainLease&& o) noexcept;
  DomainLease& operator=(DomainLease&& o) noexcept;
  DomainLease(const DomainLease&) = delete;
  DomainLease& operator=(const DomainLease&) = delete;
  ~DomainLease();

  int domain() const { return domain_; }
  int fd() const { return fd_; }  // keep open across exec (clear FD_CLOEXEC) to hand it to a child
  static std::string lock_dir();

 private:
  DomainLease(int domain, int fd) : domain_(domain), fd_(fd) {}
  int domain_ = -1, fd_ = -1;
};

}  // namespace sm::domain
