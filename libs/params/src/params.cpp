#include "spacemind/params/params.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace sm {

const char* to_string(ParamType type) {
  switch (type) {
    case ParamType::Bool: return "bool";
    case ParamType::Int: return "int";
    case ParamType::Double: return "double";
    case ParamType::String: return "string";
  }
  return "?";
}

std::string to_text(const ParamValue& value) {
  struct V {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const {
      std::ostringstream o;
      o << d;
      return o.str();
    }
    std::string operator()(const std::string& s) const { return s; }
  };
  return std::visit(V{}, value);
}

ParamSpec ParamSpec::Required(std::string name, ParamType type, std::string unit, std::string description) {
  ParamSpec s;
  s.name = std::move(name);
  s.type = type;
  s.unit = std::move(unit);
  s.description = std::move(description);
  return s;
}
ParamSpec ParamSpec::Bool(std::string name, bool def, std::string description) {
  ParamSpec s = Required(std::move(name), ParamType::Bool, "", std::move(description));
  s.default_text = def ? "true" : "false";
  return s;
}
ParamSpec ParamSpec::Int(std::string name, std::int64_t def, std::string unit, std::string description) {
  ParamSpec s = Required(std::move(name), ParamType::Int, std::move(unit), std::move(description));
  s.default_text = std::to_string(def);
  return s;
}
ParamSpec ParamSpec::Double(std::string name, double def, std::string unit, std::string description) {
  ParamSpec s = Required(std::move(name), ParamType::Double, std::move(unit), std::move(description));
  s.default_text = to_text(ParamValue(def));
  return s;
}
ParamSpec ParamSpec::String(std::string name, std::string def, std::string description) {
  ParamSpec s = Required(std::move(name), ParamType::String, "", std::move(description));
  s.default_text = std::move(def);
  return s;
}

namespace {
std::string expectation(const ParamSpec& spec) {
  std::ostringstream o;
  switch (spec.type) {
    case ParamType::Bool: o << "true or false"; break;
    case ParamType::Int: o << "an integer"; break;
    case ParamType::Double: o << "a number"; break;
    case ParamType::String:
      if (!spec.choices.empty()) {
        o << "one of ";
        for (std::size_t i = 0; i < spec.choices.size(); ++i) o << (i ? ", " : "") << spec.choices[i];
      } else {
        o << "a string";
      }
      break;
  }
  if (!spec.unit.empty()) o << " in " << spec.unit;
  if (spec.min && spec.max)
    o << " between " << *spec.min << " and " << *spec.max;
  else if (spec.min)
    o << " >= " << *spec.min;
  else if (spec.max)
    o << " <= " << *spec.max;
  return o.str();
}
}  // namespace

std::optional<ParamValue> parse_param(const ParamSpec& spec, const std::string& text, std::string* error) {
  auto fail = [&]() -> std::optional<ParamValue> {
    if (error) *error = "expects " + expectation(spec) + ", got '" + text + "'";
    return std::nullopt;
  };
  auto in_range = [&](double v) { return (!spec.min || v >= *spec.min) && (!spec.max || v <= *spec.max); };
  switch (spec.type) {
    case ParamType::Bool:
      if (text == "true" || text == "1" || text == "yes") return ParamValue(true);
      if (text == "false" || text == "0" || text == "no") return ParamValue(false);
      return fail();
    case ParamType::Int: {
      if (text.empty()) return fail();
      errno = 0;
      char* end = nullptr;
      long long v = std::strtoll(text.c_str(), &end, 10);
      if (errno != 0 || *end != '\0' || !in_range(static_cast<double>(v))) return fail();
      return ParamValue(static_cast<std::int64_t>(v));
    }
    case ParamType::Double: {
      if (text.empty()) return fail();
      errno = 0;
      char* end = nullptr;
      double v = std::strtod(text.c_str(), &end);
      if (errno != 0 || *end != '\0' || !std::isfinite(v) || !in_range(v)) return fail();
      return ParamValue(v);
    }
    case ParamType::String:
      if (!spec.choices.empty()) {
        bool ok = false;
        for (const auto& c : spec.choices) ok = ok || c == text;
        if (!ok) return fail();
      }
      return ParamValue(text);
  }
  return fail();
}

std::vector<std::string> Params::load(const std::map<std::string, std::string>& text) {
  std::vector<std::string> errors;
  values_.clear();
  for (const auto& [name, value] : text) {
    if (!spec(name)) errors.push_back(name + ": unknown parameter");
  }
  for (const auto& s : specs_) {
    auto it = text.find(s.name);
    const std::string* src = nullptr;
    if (it != text.end())
      src = &it->second;
    else if (s.default_text)
      src = &*s.default_text;
    if (!src) {
      errors.push_back(s.name + ": required parameter is missing (" + expectation(s) + ")");
      continue;
    }
    std::string err;
    auto v = parse_param(s, *src, &err);
    if (!v) {
      errors.push_back(s.name + ": " + err);
      continue;
    }
    values_[s.name] = *v;
  }
  return errors;
}

std::string Params::set(const std::string& name, const std::string& text) {
  const ParamSpec* s = spec(name);
  if (!s) return "unknown parameter '" + name + "'";
  if (!s->runtime) return "parameter '" + name + "' cannot be changed while running";
  std::string err;
  auto v = parse_param(*s, text, &err);
  if (!v) return name + ": " + err;
  values_[name] = *v;
  return {};
}

const ParamSpec* Params::spec(const std::string& name) const {
  for (const auto& s : specs_)
    if (s.name == name) return &s;
  return nullptr;
}

const ParamValue& Params::value(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw std::out_of_range("parameter '" + name + "' not set");
  return it->second;
}

bool Params::get_bool(const std::string& name) const { return std::get<bool>(value(name)); }
std::int64_t Params::get_int(const std::string& name) const { return std::get<std::int64_t>(value(name)); }
double Params::get_double(const std::string& name) const { return std::get<double>(value(name)); }
const std::string& Params::get_string(const std::string& name) const { return std::get<std::string>(value(name)); }

}  // namespace sm
