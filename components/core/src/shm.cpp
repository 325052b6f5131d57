#include "spacemind/core/shm.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>

namespace sm {

std::vector<std::string> fastdds_shm_files(const std::string& dir) {
  std::vector<std::string> out;
  DIR* d = opendir(dir.c_str());
  if (!d) return out;
  while (auto* e = readdir(d)) {
    std::string n = e->d_name;
    if (n.rfind("fastrtps_", 0) == 0 || n.rfind("sem.fastrtps_", 0) == 0) out.push_back(n);
  }
  closedir(d);
  return out;
}

namespace {
bool locked_by_someone(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  bool busy = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  if (!busy) ::flock(fd, LOCK_UN);
  ::close(fd);
  return busy;
}
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

// Fast DDS 2.x keeps, per segment, "fastrtps_<id>" plus a lock file "fastrtps_<id>_el" (or "_sl") that
// the owner holds with flock while alive; ports add "sem.fastrtps_port<N>_mutex". Same rule as
// `fastdds shm clean`.
int clean_fastdds_shm(const std::string& dir) {
  int removed = 0;
  const auto files = fastdds_shm_files(dir);
  // A port that only senders opened (its listener died first) has no lock file at all.
  for (const auto& n : files) {
    if (n.rfind("fastrtps_port", 0) != 0 || ends_with(n, "_el") || ends_with(n, "_sl")) continue;
    if (::access((dir + "/" + n + "_el").c_str(), F_OK) == 0 || ::access((dir + "/" + n + "_sl").c_str(), F_OK) == 0) continue;
    for (const std::string& f : {dir + "/" + n, dir + "/sem." + n + "_mutex"})
      if (::unlink(f.c_str()) == 0) ++removed;
  }
  for (const auto& n : files) {
    if (n.rfind("fastrtps_", 0) != 0 || !(ends_with(n, "_el") || ends_with(n, "_sl"))) continue;
    std::string lock = dir + "/" + n;
    if (locked_by_someone(lock)) continue;
    std::string base = n.substr(0, n.size() - 3);
    for (const std::string& f : {lock, dir + "/" + base, dir + "/sem." + base + "_mutex"}) {
      if (::unlink(f.c_str()) == 0) ++removed;
    }
  }
  return removed;
}

}  // namespace sm
