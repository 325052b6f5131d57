// The ground's one Cyclone DDS participant: a reader on every topic of the table (topic_table.hpp),
// each sample taken once as its wire bytes (CDR, for the recorder) and decoded (the idlc C struct,
// for the console), with the writer's source stamp and this host's receive stamp.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "topic_table.hpp"

namespace sm::ground {

struct CapturedSample {
  std::size_t topic_index;  // into ground_topics()
  const GroundTopic* topic;
  const unsigned char* cdr;  // serialized sample, starting with the 4-byte encapsulation header
  std::size_t cdr_size;
  std::uint64_t source_ns;   // the writer's source timestamp
  std::uint64_t receive_ns;  // this host's wall clock when taken
  // The decoded idlc struct (e.g. sm_Heartbeat), decoded on first use: a recorder that keeps only
  // the bytes never copies a frame into a struct. nullptr when the bytes do not decode. Valid
  // during the call.
  const void* sample() const { return decode(); }
  std::function<const void*()> decode;
};

class Capture {
 public:
  using Sink = std::function<void(const CapturedSample&)>;
  // Joins the domain and creates every reader; throws std::runtime_error naming what failed.
  Capture(int domain, std::vector<Sink> sinks);
  ~Capture();  // stops the thread, leaves the domain
  Capture(const Capture&) = delete;
  Capture& operator=(const Capture&) = delete;

  void start();  // the taking thread
  void stop();
  int participant() const { return participant_; }  // for writers of the ground's own (commands)
  std::uint64_t taken() const { return taken_.load(); }
  // Samples a reader reported lost or rejected (history overflow, resource limits), per topic index.
  std::vector<std::uint64_t> lost() const;

 private:
  void loop();
  void drain(std::size_t index);
  int participant_ = 0;
  int waitset_ = 0;
  std::vector<int> readers_;
  std::vector<Sink> sinks_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> taken_{0};
  std::thread thread_;
  std::vector<unsigned char> buffer_;
};

// Wall clock in ns since the Unix epoch (the stamp the flight side uses).
std::uint64_t wall_ns();

}  // namespace sm::ground
