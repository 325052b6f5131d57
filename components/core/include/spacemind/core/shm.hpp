// Fast DDS shared-memory housekeeping.
#pragma once

#include <string>
#include <vector>

namespace sm {

// Names of Fast DDS files in /dev/shm (segments, ports, their locks and mutexes).
std::vector<std::string> fastdds_shm_files(const std::string& dir = "/dev/shm");

// Removes Fast DDS segments and ports whose lock file no process holds (left by a killed process).
// Files in use are never touched. Returns the number of files removed.
int clean_fastdds_shm(const std::string& dir = "/dev/shm");

}  // namespace sm
