// The container: hosts the components of one process on one participant, drives their lifecycle,
// and stops them on SIGINT/SIGTERM or when one accepts a shutdown command.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace sm {

struct HostedComponent {
  std::string name;
  std::string type;
  std::map<std::string, std::string> params;  // already substituted
};

struct ContainerOptions {
  int domain_id = 0;
  std::string process;
  std::string profile_file;  // Fast DDS profile, empty: environment / defaults
  int participant_id = -1;   // see bus::ParticipantOptions
  std::vector<HostedComponent> components;
  std::vector<std::string> deployment_components;  // every component of the deployment (all processes)
};

// Returns the process exit code: 0 after a clean stop, 2 when a component could not be created,
// configured or activated.
int run_container(const ContainerOptions& options);

}  // namespace sm
