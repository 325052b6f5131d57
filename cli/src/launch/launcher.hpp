// The launcher: validates a deployment, starts its services and processes, forwards their logs with
// a prefix, restarts processes per policy (also when health reports one silent), and stops
// everything cleanly on SIGINT/SIGTERM, leaving no process, service or shared-memory segment behind.
#pragma once

#include <map>
#include <optional>
#include <string>

namespace sm {

struct LaunchOptions {
  std::string deployment_file;
  std::optional<int> domain_override;
  std::optional<std::string> transport_override;
  double duration_s = 0;                    // > 0: stop cleanly after this long
  std::string self_exe;                     // the spacemind binary, run as "spacemind container ..." for each process
  std::map<std::string, std::string> args;  // <arg> values (--arg NAME=VALUE)
  std::string status_file;                  // non-empty: the machine-readable status (launch_status.hpp), kept up to date
  std::string host;                         // a deployment with <host>s: the part this host runs (--host NAME)
};

// Exit code (spacemind/exit_codes.hpp): kOk clean stop, kFailed a required process or a service
// failed (or one did not start), kInvalid an invalid deployment (nothing was started).
int launch(const LaunchOptions& options);

// Transport resolution shared by launcher and tools: Fast DDS profile file and CYCLONEDDS_URI value.
struct TransportFiles {
  std::string fastdds_profile;
  std::string cyclonedds_uri;
};
std::optional<TransportFiles> resolve_transport(const std::string& transport, std::string* error);

}  // namespace sm
