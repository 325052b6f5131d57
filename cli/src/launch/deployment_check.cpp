// The deployment's components checked against the registry (deployment.hpp): <defaults> handed to every
// component that declares the param, then each component's type, params, values and variables.
#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "deployment.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/core/registry.hpp"

namespace sm {

namespace {
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}
}  // namespace

using cli::closest;

// Each default goes to every component whose type declares the param and does not set it.
void apply_defaults(Deployment& d, const Registry& registry, std::vector<Diagnostic>& errors) {
  auto error = [&](int line, std::string message, std::string fix = {}) {
    errors.push_back({d.file, line, std::move(message), std::move(fix)});
  };
  for (const auto& def : d.defaults) {
    bool taken = false;
    for (auto& p : d.processes)
      for (auto& c : p.components) {
        const auto* entry = registry.find(c.type);
        if (!entry) continue;
        const bool declares =
            std::any_of(entry->info.params.begin(), entry->info.params.end(), [&](const ParamSpec& s) { return s.name == def.name; });
        if (!declares) continue;
        taken = true;
        if (c.params.count(def.name)) continue;
        c.params[def.name] = def.value;
        c.param_lines[def.name] = def.line;
        c.from_defaults.insert(def.name);
      }
    if (!taken)
      error(def.line, "no component in this deployment has a parameter '" + def.name + "'", "remove the default, or check its name");
  }
}

void check_components(const Deployment& d, const Registry& registry, std::vector<Diagnostic>& errors) {
  auto error = [&](int line, std::string message, std::string fix = {}) {
    errors.push_back({d.file, line, std::move(message), std::move(fix)});
  };
  auto vars = service_vars(d, {});
  std::map<std::string, int> seen;  // component name -> line
  for (const auto& p : d.processes) {
    for (const auto& c : p.components) {
      if (!c.name.empty()) {
        auto [it, fresh] = seen.emplace(c.name, c.line);
        if (!fresh)
          error(c.line, "duplicate component name '" + c.name + "' (first defined at line " + std::to_string(it->second) + ")",
                "give each component a unique name, e.g. name=\"" + c.name + "_2\"");
      }
      if (c.type.empty()) continue;
      const auto* entry = registry.find(c.type);
      if (!entry) {
        std::string near = closest(c.type, registry.types());
        error(c.line, "unknown component type '" + c.type + "'",
              near.empty() ? "registered types: " + join(registry.types()) : "did you mean type=\"" + near + "\"?");
        continue;
      }
      Params params(entry->info.params);
      std::vector<std::string> names;
      for (const auto& s : entry->info.params) names.push_back(s.name);
      for (const auto& [pname, raw] : c.params) {
        int line = c.param_lines.at(pname);
        const ParamSpec* spec = params.spec(pname);
        if (!spec) {
          std::string near = closest(pname, names);
          error(line, "component type '" + c.type + "' has no parameter '" + pname + "'",
                near.empty() ? (names.empty() ? "remove it: this type takes no parameters" : "parameters: " + join(names))
                             : "did you mean name=\"" + near + "\"?");
          continue;
        }
        std::string unknown;
        auto text = substitute(raw, vars, &unknown);
        if (!text) {
          std::vector<std::string> known;
          for (const auto& kv : vars) known.push_back("${" + kv.first + "}");
          error(line, "parameter '" + pname + "' uses unknown variable '" + unknown + "'", "known: " + join(known));
          continue;
        }
        std::string err;
        if (!parse_param(*spec, *text, &err))
          error(line,
                "parameter '" + pname + "' of '" + c.name + "'" + (c.from_defaults.count(pname) ? " (from <defaults>)" : "") + " " + err,
                "value=\"" + (spec->default_text ? *spec->default_text : std::string("...")) + "\"");
      }
      for (const auto& s : entry->info.params) {
        if (!s.default_text && !c.params.count(s.name))
          error(c.line, "component '" + c.name + "' (" + c.type + ") is missing required parameter '" + s.name + "'",
                "<param name=\"" + s.name + "\" value=\"...\"/>  (" + to_string(s.type) + (s.unit.empty() ? "" : ", " + s.unit) + ": " +
                    s.description + ")");
      }
    }
  }
}

}  // namespace sm
