// ${...} substitution and the variables a deployment's commands and params see (deployment.hpp).
#include <map>
#include <optional>
#include <string>

#include "deployment.hpp"

namespace sm {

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

std::map<std::string, std::string> service_vars(const Deployment& d, const std::map<std::string, int>& ports, const std::string& bin_dir) {
  std::map<std::string, std::string> vars;
  vars["spacemind.bin"] = bin_dir.empty() ? "/usr/local/bin" : bin_dir;
  vars["deployment.name"] = d.name;
  vars["deployment.domain"] = std::to_string(d.domain_id);
  for (const auto& s : d.services) {
    vars[s.name + ".host"] = "127.0.0.1";
    auto it = ports.find(s.name);
    int port = it != ports.end() ? it->second : (s.auto_port ? 1 : s.port);
    vars[s.name + ".port"] = std::to_string(port);
    vars[s.name + ".url"] = "http://127.0.0.1:" + std::to_string(port);
  }
  for (const auto& a : d.args) {
    std::string unknown;
    auto v = substitute(a.value, vars, &unknown);
    vars["arg." + a.name] = v ? *v : a.value;
  }
  return vars;
}

}  // namespace sm
