// The deployment XML: the whole system in one file. Parsed and validated against the component
// registry before anything starts; every error names the file, the line and what to write instead.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace sm {

class Registry;

struct ComponentDecl {
  std::string name;
  std::string type;
  std::map<std::string, std::string> params;  // raw text, may contain ${service.var}; <defaults> merged in
  std::map<std::string, int> param_lines;
  std::set<std::string> from_defaults;  // params that came from <defaults>
  int line = 0;
};

enum class RestartPolicy { Never, OnFailure };

struct ProcessDecl {
  std::string name;
  std::string host;  // the <host> it runs on (empty: a deployment without hosts: this one)
  RestartPolicy restart = RestartPolicy::Never;
  int max_restarts = 3;
  bool required = true;
  std::map<std::string, std::string> env;
  std::vector<ComponentDecl> components;
  int line = 0;
};

// A program started before the processes, e.g. redis-server on a free loopback port.
struct ServiceDecl {
  std::string name;
  std::string host;                  // the <host> it runs on (empty: a deployment without hosts: this one)
  std::string type;                  // "redis-server" or "exec"
  std::vector<std::string> command;  // exec: program and arguments (no shell); ${port} is substituted
  bool auto_port = true;             // pick a free 127.0.0.1 port
  int port = 0;                      // when not auto
  std::string ready = "tcp";         // exec readiness: "tcp" (port accepts) or "none"
  // scene-reset="true": a simulated backend whose scene is reset between warm episodes (its command
  // may then differ from episode to episode: the differences go to it as a scene reset)
  bool scene_reset = false;
  // redis-server: its password (requirepass) from a mode-600 file or an environment variable, never a
  // command line; ${NAME.password_file} and ${NAME.password_env} hand the same source to its clients
  std::string password_file, password_env;
  int line = 0;
};

// A deployment argument: <arg name="task" default="rendezvous-hold-front" doc="..."/>, used as
// ${arg.task}, set with `spacemind launch FILE --arg task=search-then-approach`. A default may use
// service variables (e.g. "${vlm.url}/v1"); they are substituted when the services are known.
struct ArgDecl {
  std::string name, value, doc;
  int line = 0;
};

// A deployment-wide param value: <defaults><param name="model" value="${arg.model}"/></defaults>.
// Every component whose type declares a param of that name gets it, unless the component sets the
// param itself; a default that no component takes is an error. So a value the system shares (the
// model, its endpoint, the episode folder) is stated once.
struct DefaultDecl {
  std::string name, value;
  int line = 0;
};

// A computer of a deployment that spans several: <host name="flight" address="10.0.0.1"/>. Each
// process and service then names its host; `spacemind launch FILE --host NAME` starts that host's
// part. DDS discovers across hosts through the addresses (initial peers), or by multicast.
struct HostDecl {
  std::string name;
  std::string address;  // an IPv4 address the other hosts reach this one at
  int line = 0;
};

struct Deployment {
  std::string file;
  std::vector<ArgDecl> args;
  std::vector<DefaultDecl> defaults;  // already applied to the components' params
  std::string name;
  int domain_id = 0;
  std::string transport = "loopback";  // "loopback", "tuned" or a path to a Fast DDS profile file
  std::map<std::string, std::string> env;
  std::vector<ServiceDecl> services;
  std::vector<ProcessDecl> processes;
  std::vector<HostDecl> hosts;      // empty: everything runs on the host that launches it
  std::string discovery = "peers";  // with hosts: peers (unicast to every host's address) or multicast
  // DDS Security: a PKI folder (spacemind pki; relative to the file), "none" (open), or "" (not
  // said: open on one host; refused across hosts, where secure is the default)
  std::string security;
  int line = 1;  // of <deployment>

  const ProcessDecl* process(const std::string& name) const;
  const HostDecl* host(const std::string& name) const;
};

struct Diagnostic {
  std::string file;
  int line = 0;
  std::string message;
  std::string fix;  // what to write instead; may be empty
  std::string str() const;
};

struct LoadResult {
  std::optional<Deployment> deployment;
  std::vector<Diagnostic> errors;
  bool ok() const { return deployment.has_value() && errors.empty(); }
  std::string report() const;  // all errors, one per line (plus fix lines)
};

// Parses and validates. Component types and params are checked against the registry.
// overrides: argument values by name; an unknown name is an error.
LoadResult load_deployment(const std::string& path, const Registry& registry, const std::map<std::string, std::string>& overrides = {});

// deployment_check.cpp: each <defaults> value to every component whose type declares the param and does
// not set it; then every component's type, params (names, values, ${...} variables) against the registry.
void apply_defaults(Deployment& d, const Registry& registry, std::vector<Diagnostic>& errors);
void check_components(const Deployment& d, const Registry& registry, std::vector<Diagnostic>& errors);

// The host map's rules (deployment_hosts.cpp): with hosts, every process and service names a declared
// one; names and addresses unique; no loopback address; a transport that reaches other hosts; a
// service's port fixed where another host may need it.
std::vector<Diagnostic> check_hosts(const Deployment& d);
// A deployment with a PKI folder (security="DIR"): the folder is one, and every process has its identity
// and permissions in it (what `spacemind pki issue DIR --deployment FILE` makes). validate and launch
// check it; the loader does not (pki issue loads the deployment to learn its processes).
std::vector<Diagnostic> check_security(const Deployment& d);
// "flight (10.0.0.1): processes flight, agent; io (10.0.0.2): services redis, sim; processes io"
std::string describe_hosts(const Deployment& d);

// Replaces ${name} by vars[name]. Unknown names: returns nullopt and sets *unknown to the name.
std::optional<std::string> substitute(const std::string& text, const std::map<std::string, std::string>& vars, std::string* unknown);

// Variables a deployment's services provide (${redis.host}, ${redis.port}, ...). With ports empty,
// placeholder values are used (for validation before anything has started).
// ${spacemind.bin} is the folder of the spacemind executable (bin_dir; a placeholder when empty).
// from_host: the <host> whose processes and services see these values: a service on another host is
// at that host's address, one on the same host at 127.0.0.1; ${host.name} and ${host.address} are
// from_host's own.
std::map<std::string, std::string> service_vars(const Deployment& d, const std::map<std::string, int>& ports,
                                                const std::string& bin_dir = "", const std::string& from_host = "");

}  // namespace sm
