// The bus's QoS presets: the one place their reliability, durability and depth are stated. Free of
// vendor headers, so the flight bus (Fast DDS) and the ground segment (Cyclone DDS) read the same.
#pragma once

#include <cstdint>

namespace sm::bus {

// Named QoS presets. QoS is always set explicitly (vendor defaults differ between Fast and Cyclone).
enum class QosPreset {
  Sensor,     // best effort, volatile, keep last 5: small high-rate sensor data (LiDAR, pose truth)
  State,      // reliable, transient local, keep last 1: last value for late joiners (episode status)
  Command,    // reliable, volatile, keep last 32: commands and requests, never replayed to late joiners
  BulkImage,  // reliable, transient local, keep last 2: MiB-sized frames, newest wins, whole or nothing; a late reader gets the newest
  Telemetry,  // reliable, volatile, keep last 64: heartbeats, events, telemetry points, frame notices
  Record,     // reliable, transient local, keep last 256: step records (memory, the referee and a late follower see every one)
  Result,     // reliable, transient local, keep last 8: verdicts, also for a follower that joins late
};

struct QosSpec {
  bool reliable = true;
  bool transient_local = false;
  std::int32_t depth = 1;
  bool keep_all = false;  // keep all (up to depth) instead of keep last: write() blocks, then fails, when full
};

constexpr QosSpec qos_spec(QosPreset preset) {
  switch (preset) {
    case QosPreset::Sensor: return {false, false, 5};
    case QosPreset::State: return {true, true, 1};
    case QosPreset::Command: return {true, false, 32};
    case QosPreset::BulkImage: return {true, true, 2};
    case QosPreset::Telemetry: return {true, false, 64};
    case QosPreset::Record: return {true, true, 256};
    case QosPreset::Result: return {true, true, 8};
  }
  return {};
}

constexpr const char* to_string(QosPreset preset) {
  switch (preset) {
    case QosPreset::Sensor: return "sensor";
    case QosPreset::State: return "state";
    case QosPreset::Command: return "command";
    case QosPreset::BulkImage: return "bulk_image";
    case QosPreset::Telemetry: return "telemetry";
    case QosPreset::Record: return "record";
    case QosPreset::Result: return "result";
  }
  return "?";
}

// Request/reply pairs "<service>/request" and "<service>/reply": requests are commands, replies are
// kept transient-local (depth 32) so a reply that overtakes the requester's reader match still lands.
constexpr QosSpec request_qos() { return qos_spec(QosPreset::Command); }
constexpr QosSpec reply_qos() { return QosSpec{true, true, 32}; }

}  // namespace sm::bus
