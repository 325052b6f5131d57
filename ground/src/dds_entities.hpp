// The ground's readers and writers on Cyclone DDS, each with the QoS stated explicitly from a bus
// QosSpec (Cyclone's defaults differ from Fast DDS's): one place for what every ground program does.
// Handles are Cyclone's dds_entity_t (an int32); no vendor header crosses this one.
#pragma once

#include <cstdint>
#include <string>

#include "spacemind/core/qos.hpp"

struct dds_topic_descriptor;

namespace sm::ground {

// A participant on the domain; secured (the OMG builtin plugins) when $SPACEMIND_SECURITY_DIR names a
// PKI folder (spacemind pki), with the identity of $SPACEMIND_SECURITY_ROLE (else "ground"). Throws
// std::runtime_error naming a missing file or Cyclone's reason: a ground meant to be secure never
// joins open.
std::int32_t make_participant(int domain);

// Creates the topic (idlc's descriptor) and a reader / writer on it; throws std::runtime_error
// naming the topic and Cyclone's reason.
std::int32_t make_reader(std::int32_t participant, const dds_topic_descriptor* desc, const std::string& topic, const bus::QosSpec& qos);
std::int32_t make_writer(std::int32_t participant, const dds_topic_descriptor* desc, const std::string& topic, const bus::QosSpec& qos);

}  // namespace sm::ground
