// The deployment model's small parts (deployment.hpp): lookups, diagnostics, ${...} substitution and the
// variables a deployment's commands and params see.
#include <map>
#include <optional>
#include <string>

#include "deployment.hpp"

namespace sm {

const ProcessDecl* Deployment::process(const std::string& n) const {
  for (const auto& p : processes)
    if (p.name == n) return &p;
  return nullptr;
}

const HostDecl* Deployment::host(const std::string& n) const {
  for (const auto& h : hosts)
    if (h.name == n) return &h;
  return nullptr;
}

std::string Diagnostic::str() const {
  std::string s = file + ":" + std::to_string(line) + ": error: " + message;
  if (!fix.empty()) s += "\n    fix: " + fix;
  return s;
}

std::string LoadResult::report() const {
  std::string out;
  for (const auto& e : errors) out += e.str() + "\n";
  return out;
}

std::optional<std::string> substitute(const std::string& text, const std::map<std::string, std::string>& vars, std::string* unknown) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    auto start = text.find("${", i);
    if (start == std::string::npos) {
      out += text.substr(i);
      break;
    }
    auto end = text.find('}', start);
    if (end == std::string::npos) {
      if (unknown) *unknown = text.substr(start);
      return std::nullopt;
    }
    out += text.substr(i, start - i);
    std::string key = text.substr(start + 2, end - start - 2);
    auto it = vars.find(key);
    if (it == vars.end()) {
      if (unknown) *unknown = key;
      return std::nullopt;
    }
    out += it->second;
    i = end + 1;
  }
  return out;
}

std::map<std::string, std::string> service_vars(const Deployment& d, const std::map<std::string, int>& ports, const std::string& bin_dir,
                                                const std::string& from_host) {
  std::map<std::string, std::string> vars;
  vars["spacemind.bin"] = bin_dir.empty() ? "/usr/local/bin" : bin_dir;
  vars["deployment.name"] = d.name;
  vars["deployment.domain"] = std::to_string(d.domain_id);
  const HostDecl* own = d.host(from_host);
  vars["host.name"] = own ? own->name : "";
  vars["host.address"] = own ? own->address : "127.0.0.1";
  for (const auto& s : d.services) {
    // on a deployment with hosts, a service on another host is reached at that host's address
    const HostDecl* h = s.host.empty() || s.host == from_host ? nullptr : d.host(s.host);
    const std::string address = h && !h->address.empty() ? h->address : "127.0.0.1";
    vars[s.name + ".host"] = address;
    auto it = ports.find(s.name);
    int port = it != ports.end() ? it->second : (s.auto_port ? 1 : s.port);
    vars[s.name + ".port"] = std::to_string(port);
    vars[s.name + ".url"] = "http://" + address + ":" + std::to_string(port);
    if (s.type == "redis-server") {
      vars[s.name + ".password_file"] = s.password_file;  // where the secret is, never the secret
      vars[s.name + ".password_env"] = s.password_env;
    }
  }
  for (const auto& a : d.args) {
    std::string unknown;
    auto v = substitute(a.value, vars, &unknown);
    vars["arg." + a.name] = v ? *v : a.value;
  }
  return vars;
}

}  // namespace sm
