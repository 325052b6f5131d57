#include "dds_entities.hpp"

#include <dds/dds.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <utility>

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

std::int32_t make_participant(int domain) {
  const char* dir = std::getenv("SPACEMIND_SECURITY_DIR");
  dds_qos_t* qos = nullptr;
  if (dir && *dir) {
    const char* role_env = std::getenv("SPACEMIND_SECURITY_ROLE");
    const std::string d = dir, role = role_env && *role_env ? role_env : "ground";
    const char* plugins_env = std::getenv("SPACEMIND_CYCLONE_SECURITY_PLUGINS");
    const std::string plugins = plugins_env && *plugins_env ? plugins_env : SM_CYCLONE_SECURITY_PLUGINS;
    const std::pair<const char*, std::string> files[] = {
        {"dds.sec.auth.identity_ca", d + "/ca.pem"},
        {"dds.sec.auth.identity_certificate", d + "/identities/" + role + ".pem"},
        {"dds.sec.auth.private_key", d + "/identities/" + role + ".key"},
        {"org.eclipse.cyclonedds.sec.auth.crl", d + "/crl.pem"},
        {"dds.sec.access.permissions_ca", d + "/ca.pem"},
        {"dds.sec.access.governance", d + "/governance.p7s"},
        {"dds.sec.access.permissions", d + "/permissions/" + role + ".p7s"},
    };
    for (const auto& [name, path] : files)
      if (!std::filesystem::exists(path))
        throw std::runtime_error("DDS Security: " + path + " is missing (role " + role + "; spacemind pki issue " + d + " " + role + ")");
    const std::pair<const char*, std::string> libraries[] = {
        {"auth", "authentication"}, {"access", "access_control"}, {"crypto", "crypto"}};
    qos = dds_create_qos();
    for (const auto& [name, path] : files) dds_qset_prop(qos, name, ("file:" + path).c_str());
    for (const auto& [kind, init] : libraries) {
      const std::string lib = plugins + "/libdds_security_" + (std::string(kind) == "access" ? "ac" : kind) + ".so";
      if (!std::filesystem::exists(lib))
        throw std::runtime_error("DDS Security: Cyclone's plugin " + lib +
                                 " is missing ($SPACEMIND_CYCLONE_SECURITY_PLUGINS names their folder)");
      dds_qset_prop(qos, ("dds.sec." + std::string(kind) + ".library.path").c_str(), lib.c_str());
      dds_qset_prop(qos, ("dds.sec." + std::string(kind) + ".library.init").c_str(), ("init_" + init).c_str());
      dds_qset_prop(qos, ("dds.sec." + std::string(kind) + ".library.finalize").c_str(), ("finalize_" + init).c_str());
    }
  }
  const dds_entity_t p = dds_create_participant(static_cast<dds_domainid_t>(domain), qos, nullptr);
  if (qos) dds_delete_qos(qos);
  if (p < 0)
    throw std::runtime_error("cannot create a DDS participant on domain " + std::to_string(domain) + ": " + dds_strretcode(-p) +
                             (dir && *dir ? std::string(" (DDS Security: check the PKI folder and Cyclone's log)") : std::string()));
  return p;
}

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
