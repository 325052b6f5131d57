// DDS Security for a deployment (the OMG builtin plugins, both vendors): the roles and what each may
// publish and subscribe, derived from what the components declare (ComponentInfo ports: a component
// cannot write or read a topic it does not declare), the governance document and each role's
// permissions document, and the PKI folder `spacemind pki` keeps:
//
//   DIR/ca.key (600) ca.pem            the CA: identities, governance and permissions are signed by it
//   DIR/governance.xml .p7s            every topic: join, read and write access controlled, encrypted
//   DIR/identities/ROLE.key (600) .pem one per role
//   DIR/permissions/ROLE.xml .p7s      the role's grant: its topics, default DENY
//   DIR/crl.pem                        the revoked identities
//   DIR/index.json                     serials issued, revoked, next
//
// Roles: one per process of the deployment (a DDS participant is a process), and `ground` (the
// console and recorder: reads everything, sends commands), `operator` (spacemind command, operator,
// run: reads everything, sends commands), `launcher` (reads events), and any other name given to
// `pki issue --role` gets `observer` rights (heartbeats only): the test intruder's valid certificate.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "deployment.hpp"

namespace sm {
class Registry;
}

namespace sm::security {

struct Role {
  std::string name;
  std::set<std::string> publish, subscribe;  // DDS topic names or fnmatch patterns
};

// One role per process of d: the union of its components' ports (a service: its request and reply
// topics, each the right way round) and every component's housekeeping.
std::vector<Role> process_roles(const Deployment& d, const Registry& registry);
// ground, operator, launcher; any other name: observer rights.
Role fixed_role(const std::string& name);
bool is_fixed_role(const std::string& name);

std::string governance_xml();
std::string permissions_xml(const Role& role, const std::string& subject, int days);

// spacemind pki init|issue|revoke|list (its own argument parsing: the subcommand table hands it the
// words after `pki`).
int pki_main(const std::vector<std::string>& words, const std::string& deployment_file, int days);

}  // namespace sm::security
