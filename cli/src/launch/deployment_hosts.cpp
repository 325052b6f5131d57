// The host map of a deployment that spans several computers (deployment.hpp): its rules, checked by
// the loader (so `spacemind validate` and `spacemind launch` refuse a wrong map before anything
// starts), and its description for a person.
#include <arpa/inet.h>
#include <unistd.h>

#include <map>
#include <string>
#include <vector>

#include "deployment.hpp"
#include "spacemind/cli.hpp"

namespace sm {

namespace {

std::string names_of(const std::vector<HostDecl>& hosts) {
  std::string s;
  for (const auto& h : hosts) s += (s.empty() ? "" : ", ") + h.name;
  return s;
}

// Whether `text` refers to service `svc` (${svc.host}, ${svc.port}, ${svc.url}), directly or through
// an argument whose default does.
bool refers_to(const Deployment& d, const std::string& text, const std::string& svc) {
  if (text.find("${" + svc + ".") != std::string::npos) return true;
  for (const auto& a : d.args)
    if (text.find("${arg." + a.name + "}") != std::string::npos && a.value.find("${" + svc + ".") != std::string::npos) return true;
  return false;
}

// The first host other than the service's own whose process params or service commands refer to it.
std::string remote_user(const Deployment& d, const ServiceDecl& svc) {
  for (const auto& p : d.processes) {
    if (p.host == svc.host) continue;
    for (const auto& c : p.components)
      for (const auto& [name, value] : c.params)
        if (refers_to(d, value, svc.name)) return p.host;
  }
  for (const auto& s : d.services) {
    if (s.host == svc.host) continue;
    for (const auto& w : s.command)
      if (refers_to(d, w, svc.name)) return s.host;
  }
  return "";
}

}  // namespace

std::vector<Diagnostic> check_hosts(const Deployment& d) {
  std::vector<Diagnostic> out;
  auto error = [&](int line, std::string message, std::string fix) { out.push_back({d.file, line, std::move(message), std::move(fix)}); };
  std::vector<std::string> names;
  for (const auto& h : d.hosts) names.push_back(h.name);
  auto check_ref = [&](const std::string& kind, const std::string& name, const std::string& host, int line) {
    if (d.hosts.empty()) {
      if (!host.empty())
        error(line, kind + " '" + name + "' names host '" + host + "' but the deployment declares no <host>",
              "<host name=\"" + host + "\" address=\"10.0.0.1\"/>, or remove host=");
      return;
    }
    if (host.empty()) {
      error(line, kind + " '" + name + "' names no host; this deployment spans hosts " + names_of(d.hosts),
            "host=\"" + d.hosts.front().name + "\"");
      return;
    }
    if (!d.host(host)) {
      const std::string near = cli::closest(host, names);
      error(line, kind + " '" + name + "' names an unknown host '" + host + "'",
            near.empty() ? "hosts: " + names_of(d.hosts) : "did you mean host=\"" + near + "\"?");
    }
  };
  for (const auto& s : d.services) check_ref("service", s.name, s.host, s.line);
  for (const auto& p : d.processes) check_ref("process", p.name, p.host, p.line);
  if (d.hosts.empty()) return out;

  std::map<std::string, const HostDecl*> by_name, by_address;
  for (const auto& h : d.hosts) {
    if (auto [it, fresh] = by_name.emplace(h.name, &h); !fresh)
      error(h.line, "duplicate host '" + h.name + "' (first at line " + std::to_string(it->second->line) + ")",
            "give each host a unique name");
    in_addr a{};
    if (h.address.empty()) continue;
    if (::inet_pton(AF_INET, h.address.c_str(), &a) != 1) {
      error(h.line, "host '" + h.name + "': address '" + h.address + "' is not an IPv4 address", "address=\"10.0.0.1\"");
      continue;
    }
    if ((ntohl(a.s_addr) >> 24) == 127 && d.hosts.size() > 1)
      error(h.line, "host '" + h.name + "': a loopback address (" + h.address + ") cannot be reached from the other hosts",
            "the address the other hosts reach it at, e.g. address=\"10.0.0.1\"");
    if (auto [it, fresh] = by_address.emplace(h.address, &h); !fresh)
      error(h.line, "hosts '" + it->second->name + "' and '" + h.name + "' have the same address " + h.address,
            "give each host its own address");
  }
  if (d.security.empty() && d.hosts.size() > 1)
    error(d.line, "a deployment across hosts is secured by default: say which PKI folder secures it, or that it runs open",
          "security=\"pki\" (spacemind pki init pki; spacemind pki issue pki --deployment " + d.file + "), or security=\"none\"");
  if (d.transport == "loopback" && d.hosts.size() > 1)
    error(d.line, "transport \"loopback\" cannot reach other hosts (this deployment spans " + names_of(d.hosts) + ")",
          "transport=\"tuned\" (the launcher adds every host's address as a discovery peer)");
  for (const auto& s : d.services) {
    const std::string user = remote_user(d, s);
    if (!user.empty() && s.type == "redis-server" && s.password_file.empty() && s.password_env.empty())
      error(s.line, "service '" + s.name + "' is reached from host " + user + ": a Redis open to the network needs a password",
            "password-file=\"/etc/spacemind/redis.pw\" (mode 600) or password-env=\"SPACEMIND_REDIS_PASSWORD\"");
    if (!s.auto_port) continue;
    if (!user.empty())
      error(s.line,
            "service '" + s.name + "' on host " + s.host + " has an automatic port, which host " + user + " (that uses it) cannot know",
            "port=\"" + std::string(s.type == "redis-server" ? "6379" : "8080") + "\"");
  }
  return out;
}

std::vector<Diagnostic> check_security(const Deployment& d) {
  std::vector<Diagnostic> out;
  auto error = [&](int line, std::string message, std::string fix) { out.push_back({d.file, line, std::move(message), std::move(fix)}); };
  // a PKI folder: every process has its identity and permissions (spacemind pki issue)
  if (!d.security.empty() && d.security != "none") {
    auto has = [&](const std::string& rel) { return ::access((d.security + "/" + rel).c_str(), R_OK) == 0; };
    if (!has("ca.pem") || !has("governance.p7s") || !has("crl.pem"))
      error(d.line, "security=\"" + d.security + "\" is not a PKI folder (no ca.pem, governance.p7s or crl.pem)",
            "spacemind pki init " + d.security);
    else
      for (const auto& p : d.processes)
        if (!has("identities/" + p.name + ".pem") || !has("identities/" + p.name + ".key") || !has("permissions/" + p.name + ".p7s"))
          error(p.line, "process '" + p.name + "' has no identity in " + d.security,
                "spacemind pki issue " + d.security + " --deployment " + d.file);
  }
  return out;
}

std::string describe_hosts(const Deployment& d) {
  if (d.hosts.empty()) return "one host (no <host>): every service and process on the host that launches it";
  std::string out;
  for (const auto& h : d.hosts) {
    std::string services, processes;
    for (const auto& s : d.services)
      if (s.host == h.name) services += (services.empty() ? "" : ", ") + s.name;
    for (const auto& p : d.processes)
      if (p.host == h.name) processes += (processes.empty() ? "" : ", ") + p.name;
    out += (out.empty() ? "" : "\n") + h.name + " (" + h.address + "):";
    if (!services.empty()) out += " services " + services + ";";
    out += processes.empty() ? " no process" : " processes " + processes;
  }
  return out + "\ndiscovery: " + d.discovery;
}

}  // namespace sm
