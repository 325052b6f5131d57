#include "dds_entities.hpp"

#include <dds/dds.h>

#include <stdexcept>

namespace sm::ground {

namespace {

dds_entity_t topic_of(dds_entity_t participant, const dds_topic_descriptor_t* desc, const std::string& name) {
  dds_entity_t topic = dds_create_topic(participant, desc, name.c_str(), nullptr, nullptr);
  if (topic < 0) throw std::runtime_error("cannot create topic " + name + ": " + dds_strretcode(-topic));
  return topic;
}

dds_qos_t* qos_of(const bus::QosSpec& q) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_SECS(1));
  dds_qset_durability(qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  if (q.keep_all)
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0), dds_qset_resource_limits(qos, q.depth, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  else
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.depth);
  return qos;
}

}  // namespace

std::int32_t make_reader(std::int32_t participant, const dds_topic_descriptor* desc, const std::string& topic, const bus::QosSpec& q) {
  dds_qos_t* qos = qos_of(q);
  const dds_entity_t r = dds_create_reader(participant, topic_of(participant, desc, topic), qos, nullptr);
  dds_delete_qos(qos);
  if (r < 0) throw std::runtime_error("cannot create a reader on " + topic + ": " + dds_strretcode(-r));
  return r;
}

std::int32_t make_writer(std::int32_t participant, const dds_topic_descriptor* desc, const std::string& topic, const bus::QosSpec& q) {
  dds_qos_t* qos = qos_of(q);
  const dds_entity_t w = dds_create_writer(participant, topic_of(participant, desc, topic), qos, nullptr);
  dds_delete_qos(qos);
  if (w < 0) throw std::runtime_error("cannot create a writer on " + topic + ": " + dds_strretcode(-w));
  return w;
}

}  // namespace sm::ground
