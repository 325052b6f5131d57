// Fast DDS shared-memory housekeeping.
#pragma once

#include <string>
#include <vector>

namespace sm {

// Names of Fast DDS files in /dev/shm (segments, ports, their locks and mutexes).
std::vector<std::string> fastdds_shm_files(const std::string& dir = "/dev/shm");

// Removes Fast DDS segments and ports whose lock file no process holds (left by a killed process),
// and ports that have no lock file at all (opened only by senders after their listener died).
// Files whose lock is held are never touched. Returns the number of files removed.
int clean_fastdds_shm(const std::string& dir = "/dev/shm");

}  // namespace sm
