#include "dds_security.hpp"

#include <ctime>

#include "spacemind/core/component.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"

namespace sm::security {

namespace {

std::string instance_topic(const std::string& topic, const std::string& instance) {
  std::string t = topic;
  for (auto at = t.find("{name}"); at != std::string::npos; at = t.find("{name}")) t.replace(at, 6, instance);
  // any other placeholder ("{backend}": whichever component serves it) is any name
  for (auto at = t.find('{'); at != std::string::npos; at = t.find('{')) {
    const auto end = t.find('}', at);
    if (end == std::string::npos) break;
    t.replace(at, end - at + 1, "*");
  }
  return t.rfind("rt/", 0) == 0 ? "rt/*" : t;  // ROS 2 topic names are params of the adapter
}

void housekeeping(Role& r) {
  for (const char* t : {topics::kHeartbeat, topics::kEvent, topics::kTelemetry}) r.publish.insert(t);
  r.subscribe.insert(std::string(topics::kCommandService) + "/request");
  r.publish.insert(std::string(topics::kCommandService) + "/reply");
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

std::string utc(std::time_t t) {
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string topics_xml(const char* what, const std::set<std::string>& topics) {
  if (topics.empty()) return "";
  std::string s = "        <" + std::string(what) + ">\n          <topics>\n";
  for (const auto& t : topics) s += "            <topic>" + xml_escape(t) + "</topic>\n";
  return s + "          </topics>\n        </" + what + ">\n";
}

}  // namespace

std::vector<Role> process_roles(const Deployment& d, const Registry& registry) {
  std::vector<Role> roles;
  for (const auto& p : d.processes) {
    Role r{p.name, {}, {}};
    for (const auto& c : p.components) {
      housekeeping(r);
      const auto* entry = registry.find(c.type);
      if (!entry) continue;
      for (const auto& port : entry->info.ports) {
        const std::string t = instance_topic(port.topic, c.name);
        switch (port.kind) {
          case PortKind::Publishes: r.publish.insert(t); break;
          case PortKind::Subscribes: r.subscribe.insert(t); break;
          case PortKind::Serves: r.subscribe.insert(t + "/request"), r.publish.insert(t + "/reply"); break;
          case PortKind::Calls: r.publish.insert(t + "/request"), r.subscribe.insert(t + "/reply"); break;
        }
      }
    }
    roles.push_back(std::move(r));
  }
  return roles;
}

bool is_fixed_role(const std::string& name) { return name == "ground" || name == "operator" || name == "launcher"; }

Role fixed_role(const std::string& name) {
  Role r{name, {}, {}};
  const std::string cmd = topics::kCommandService;
  if (name == "ground" || name == "operator") {
    r.subscribe = {"*"};
    r.publish = {cmd + "/request"};
  } else if (name == "launcher") {
    r.subscribe = {topics::kEvent, topics::kHeartbeat};
  } else {
    r.subscribe = {topics::kHeartbeat};  // observer: sees who is alive, nothing else
  }
  return r;
}

std::string governance_xml() {
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- SpaceMind's DDS Security governance (spacemind pki init): no unauthenticated participant joins;
     discovery, liveliness and every topic's metadata and data are encrypted; every read and write is
     checked against the participant's signed permissions. Domains 0..230: Cyclone DDS 0.10 refuses a
     governance or permissions document that names a domain above 230. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>230</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)";
}

std::string permissions_xml(const Role& role, const std::string& subject, int days) {
  const std::time_t now = std::time(nullptr);
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- SpaceMind permissions of role )" +
         xml_escape(role.name) + R"( (spacemind pki issue): what its participant may publish and subscribe. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name=")" +
         xml_escape(role.name) + R"(">
      <subject_name>)" +
         xml_escape(subject) + R"(</subject_name>
      <validity>
        <not_before>)" +
         utc(now - 3600) + R"(</not_before>
        <not_after>)" +
         utc(now + static_cast<std::time_t>(days) * 86400) + R"(</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>0</min><max>230</max></id_range>
        </domains>
)" + topics_xml("publish", role.publish) +
         topics_xml("subscribe", role.subscribe) + R"(      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)";
}

}  // namespace sm::security
