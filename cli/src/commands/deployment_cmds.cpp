// The deployment's own subcommands: launch, validate, container (what the launcher runs per
// process), components (the registry's types) and command (one command to a component).
#include <cstdio>
#include <map>
#include <string>

#include "commands.hpp"
#include "deployment.hpp"
#include "launcher.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/container.hpp"
#include "spacemind/core/docs.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/exit_codes.hpp"

namespace sm::cli {

namespace {

// --arg NAME=VALUE, each.
bool deployment_args(const Parsed& a, std::map<std::string, std::string>* out) {
  auto range = a.options.equal_range("arg");
  for (auto it = range.first; it != range.second; ++it) {
    auto eq = it->second.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::fprintf(stderr, "--arg needs NAME=VALUE, got '%s'\n", it->second.c_str());
      return false;
    }
    (*out)[it->second.substr(0, eq)] = it->second.substr(eq + 1);
  }
  return true;
}

}  // namespace

int cmd_launch(const Parsed& a, const std::string& self_exe) {
  if (a.positional.size() != 1) return usage_error("launch", "give one deployment FILE.xml");
  sm::LaunchOptions o;
  o.deployment_file = a.positional[0];
  o.self_exe = self_exe;
  if (a.has("domain")) o.domain_override = static_cast<int>(a.integer("domain"));
  if (a.has("transport")) o.transport_override = a.get("transport");
  if (a.has("duration")) o.duration_s = a.number("duration");
  o.status_file = a.get("status");
  o.host = a.get("host");
  if (!deployment_args(a, &o.args)) return sm::exit_code::kUsage;
  return sm::launch(o);
}

int cmd_validate(const Parsed& a, const std::string&) {
  if (a.positional.size() != 1) return usage_error("validate", "give one deployment FILE.xml");
  std::map<std::string, std::string> args;
  if (!deployment_args(a, &args)) return sm::exit_code::kUsage;
  auto r = sm::load_deployment(a.positional[0], sm::Registry::instance(), args);
  if (r.ok())
    for (auto& e : sm::check_security(*r.deployment)) r.errors.push_back(std::move(e));
  if (!r.ok()) {
    std::fputs(r.report().c_str(), stderr);
    return 2;
  }
  std::printf("%s: valid (%zu process(es), %zu service(s))\n", a.positional[0].c_str(), r.deployment->processes.size(),
              r.deployment->services.size());
  if (!r.deployment->hosts.empty()) std::printf("hosts:\n%s\n", sm::describe_hosts(*r.deployment).c_str());
  const std::string& sec = r.deployment->security;
  std::printf("security: %s\n", sec.empty() || sec == "none"
                                    ? "none (the DDS domain is open)"
                                    : ("DDS Security, PKI folder " + sec + " (every process has its identity)").c_str());
  return 0;
}

int cmd_components(const Parsed& a, const std::string&) {
  if (a.has("markdown")) {
    const auto* e = sm::Registry::instance().find(a.get("markdown"));
    if (!e) {
      std::string known;
      for (const auto& t : sm::Registry::instance().types()) known += " " + t;
      std::fprintf(stderr, "spacemind components: no component type '%s' (types:%s)\n", a.get("markdown").c_str(), known.c_str());
      return 2;
    }
    std::fputs(sm::component_markdown(e->info).c_str(), stdout);
    return 0;
  }
  for (const auto& t : sm::Registry::instance().types()) {
    const auto* e = sm::Registry::instance().find(t);
    std::printf("%s\n    %s\n", t.c_str(), e->info.description.c_str());
    for (const auto& p : e->info.params) {
      std::printf("    param %-20s %-6s %-8s default %-10s %s\n", p.name.c_str(), sm::to_string(p.type),
                  p.unit.empty() ? "-" : p.unit.c_str(), p.default_text ? p.default_text->c_str() : "(required)", p.description.c_str());
    }
  }
  return 0;
}

int cmd_command(const Parsed& a, const std::string&) {
  const int domain = static_cast<int>(a.integer("domain"));
  std::string target = a.get("target"), name = a.get("name");
  if (target.empty() || name.empty()) return usage_error("command", "--target and --name are needed");
  const double timeout_s = a.number("timeout");
  sm::bus::Participant p({domain, "spacemind-command", ""});
  sm::bus::Client<sm::Command, sm::CommandAck> client(p, sm::topics::kCommandService);
  auto timeout = sm::bus::Millis(static_cast<long>(timeout_s * 1000));
  if (!client.wait_for_service(timeout)) {
    const auto [req, rep] = client.matched();
    std::fprintf(
        stderr,
        "no component answers commands on domain %d (within %.1f s: %zu server(s) matched the request writer, %zu the reply reader)\n",
        domain, timeout_s, req, rep);
    return 1;
  }
  sm::Command c;
  c.target(target);
  c.name(name);
  c.args_json(a.get("args", "{}"));
  auto ack = client.call(c, timeout);
  if (!ack) {
    std::fprintf(stderr, "no acknowledgement from %s within %.1f s\n", target.c_str(), timeout_s);
    return 1;
  }
  std::printf("%s %s: %s\n", ack->responder().c_str(), ack->accepted() ? "ACCEPTED" : "REJECTED", ack->message().c_str());
  return ack->accepted() ? 0 : 1;
}

int cmd_container(const Parsed& a, const std::string&) {
  std::string file = a.get("deployment"), process = a.get("process");
  if (file.empty() || process.empty()) return usage_error("container", "--deployment and --process are needed");
  auto r = sm::load_deployment(file, sm::Registry::instance());
  if (!r.ok()) {
    std::fputs(r.report().c_str(), stderr);
    return 2;
  }
  const auto* p = r.deployment->process(process);
  if (!p) {
    std::fprintf(stderr, "%s: no process named '%s'\n", file.c_str(), process.c_str());
    return 2;
  }
  sm::ContainerOptions o;
  o.process = process;
  o.domain_id = r.deployment->domain_id;
  if (a.has("domain")) o.domain_id = static_cast<int>(a.integer("domain"));
  o.profile_file = a.get("profile");
  if (a.has("participant-id")) o.participant_id = static_cast<int>(a.integer("participant-id"));
  std::map<std::string, std::string> vars = sm::service_vars(*r.deployment, {});
  auto range = a.options.equal_range("var");
  for (auto it = range.first; it != range.second; ++it) {
    auto eq = it->second.find('=');
    if (eq != std::string::npos) vars[it->second.substr(0, eq)] = it->second.substr(eq + 1);
  }
  for (const auto& proc : r.deployment->processes)
    for (const auto& c : proc.components) o.deployment_components.push_back(c.name);
  for (const auto& c : p->components) {
    sm::HostedComponent hc{c.name, c.type, {}};
    for (const auto& [k, v] : c.params) {
      std::string unknown;
      auto t = sm::substitute(v, vars, &unknown);
      if (!t) {
        std::fprintf(stderr, "%s: unknown variable '%s'\n", c.name.c_str(), unknown.c_str());
        return 2;
      }
      hc.params[k] = *t;
    }
    o.components.push_back(std::move(hc));
  }
  return sm::run_container(o);
}

}  // namespace sm::cli
