// The flight recorder: every sample the capture takes, into MCAP files (libs/mcap), one channel per
// topic with its OMG IDL schema and the CDR bytes as they came off the wire, the receive stamp as
// log time and the writer's source stamp as publish time. Camera frames also go to a channel in the
// ROS 2 image schema, which Foxglove displays. Chunks are flushed at least once a second, so a
// recorder killed with -9 loses at most the last second; files rotate by size or per episode.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture.hpp"
#include "spacemind/mcap/mcap.hpp"

namespace sm::ground {

struct RecorderOptions {
  std::string dir;                   // created if missing
  std::string prefix = "spacemind";  // file names: <prefix>-<n>[-<episode>].mcap
  std::uint64_t split_bytes = 0;     // rotate when a file reaches this size (0: never)
  bool split_per_episode = false;    // rotate when a new episode starts
  bool foxglove_images = true;       // also write camera frames as ROS 2 images
  mcap::Compression compression = mcap::Compression::Zstd;
  double flush_period_s = 1.0;  // the longest a sample waits in an open chunk
};

struct RecorderStats {
  std::uint64_t messages = 0, bytes = 0, files = 0;
  std::string current_file;
};

class Recorder {
 public:
  explicit Recorder(RecorderOptions options);  // opens the first file; throws naming the path
  ~Recorder();                                 // closes (summary and footer)
  void on_sample(const CapturedSample& s);     // any thread; serialized inside
  void tick();                                 // flushes a chunk older than flush_period_s (call often)
  void close();
  RecorderStats stats() const;
  std::vector<std::string> files() const;
  std::string error() const;  // the first write error (recording stopped), empty if none

 private:
  struct Channels {
    std::map<std::size_t, std::uint16_t> by_topic;  // topic index -> channel id
    std::map<std::size_t, std::uint32_t> sequence;
    std::uint16_t image_channel = 0;
    std::uint16_t compressed_image_channel = 0;
    std::uint32_t image_sequence = 0;
  };
  void open_next(const std::string& episode);
  void close_current();
  void rotate(const std::string& episode);
  std::uint16_t channel_for(std::size_t topic_index);
  void write_foxglove_image(const CapturedSample& s);
  void write(std::uint16_t channel, std::uint32_t seq, const CapturedSample& s, const void* data, std::size_t size);

  RecorderOptions options_;
  mutable std::mutex mu_;
  std::unique_ptr<mcap::Writer> writer_;
  Channels channels_;
  std::vector<std::string> files_;
  std::string episode_;
  std::uint64_t messages_ = 0, messages_in_file_ = 0, closed_bytes_ = 0;
  std::uint64_t chunk_opened_ns_ = 0;  // steady clock, when the open chunk got its first message (0: empty)
  std::string error_;
};

// A file-name-safe form of an episode id: letters, digits, '-', '_' and '.', never starting with '.'.
std::string safe_file_part(const std::string& s);

}  // namespace sm::ground
