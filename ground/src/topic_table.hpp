// Every topic the flight side publishes, as the ground segment subscribes to it: name, IDL type,
// the IDL file that defines it, and the writer's QoS preset (the reader asks for no more than the
// writer offers, or the two never match). Names come from components/core topics.hpp, presets from
// qos.hpp: the ground states neither fact again.
#pragma once

#include <string>
#include <vector>

#include "spacemind/core/qos.hpp"

struct dds_topic_descriptor;  // Cyclone's, opaque here: vendor headers stay in the .cpp files

namespace sm::ground {

enum class TopicKind {
  Housekeeping,  // heartbeats, events, telemetry points, commands and acks
  Sensor,        // camera, segmentation, LiDAR, frame notices, propulsion, perception's estimate
  Command,       // motion and exposure commands, control's ledger
  Record,        // steps, routes, episodes, mutations, verdicts, service traffic
  Truth,         // hidden truth: shown only when asked for, labelled as truth
};

struct GroundTopic {
  std::string name;                        // "sm/sensor/image"
  std::string type_name;                   // "sm::Image", the IDL's module-qualified name
  std::string idl_file;                    // "Sensors.idl"
  const dds_topic_descriptor* descriptor;  // idlc's descriptor (Cyclone)
  bus::QosSpec qos;                        // the writer's
  TopicKind kind;
};

// The table, in a fixed order (a recording's channel ids follow it).
const std::vector<GroundTopic>& ground_topics();
// nullptr when the topic is not one of ours.
const GroundTopic* find_topic(const std::string& name);

// The reader QoS the ground uses for a writer's: the same reliability and durability, a deeper
// history so that a burst is taken before anything is overwritten.
bus::QosSpec ground_reader_qos(const GroundTopic& t);

}  // namespace sm::ground
