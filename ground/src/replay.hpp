// Replay: a recording published back onto a DDS domain, each message on its topic with the QoS of
// the topic table, at the recorded pace scaled by a rate, so the console (and any subscriber) sees
// a recorded episode as if live. Channels that are not one of our IDL topics (the ROS 2 image copy)
// are skipped.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

namespace sm::ground {

struct ReplayOptions {
  std::string file;
  int domain = 0;
  double rate = 1.0;          // 2: twice as fast; 0: as fast as possible
  double wait_readers_s = 0;  // before the first message, wait (bounded) until every writer has a reader
  double linger_s = 2;        // after the last, keep the writers (their late-joiner history) this long
};

struct ReplayStats {
  std::uint64_t published = 0, skipped = 0, malformed = 0;
  bool truncated = false;
  bool readers_matched = true;
};

// Throws std::runtime_error for a file that cannot be read or a DDS failure.
ReplayStats replay(const ReplayOptions& options, const std::atomic<bool>& stop);

}  // namespace sm::ground
