#include "spacemind/cli.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace sm::cli {

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// " (integer 0 to 232, default 0)", from a typed option's spec
std::string typed_note(const Option& o) {
  if (!o.spec) return "";
  const ParamSpec& sp = *o.spec;
  std::string note;
  auto num = [](double v) {
    char b[32];
    if (v == std::floor(v) && std::fabs(v) < 1e15)
      std::snprintf(b, sizeof b, "%.0f", v);
    else
      std::snprintf(b, sizeof b, "%g", v);
    return std::string(b);
  };
  if (sp.type == ParamType::Int || sp.type == ParamType::Double) {
    note = sp.type == ParamType::Int ? "integer" : "number";
    if (sp.min && sp.max) note += " " + num(*sp.min) + " to " + num(*sp.max);
    if (!sp.unit.empty()) note += " " + sp.unit;
  }
  if (sp.default_text && !sp.default_text->empty()) note += (note.empty() ? "" : ", ") + std::string("default ") + *sp.default_text;
  return note.empty() ? "" : " (" + note + ")";
}

}  // namespace

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  for (const auto& c : candidates)  // a prefix is the likeliest slip
    if (!word.empty() && (c.rfind(word, 0) == 0 || word.rfind(c, 0) == 0)) return c;
  std::string best;
  std::size_t best_d = 1000;
  for (const auto& c : candidates) {
    const auto d = edit_distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best_d <= std::max<std::size_t>(2, word.size() / 3) ? best : std::string();
}

Option Option::Int(std::string name, std::string value, std::string help, double lo, double hi, std::optional<std::int64_t> def,
                   std::string unit) {
  Option o{name, std::move(value), std::move(help)};
  o.spec = ParamSpec::Int(std::move(name), def.value_or(0), std::move(unit), o.help).range(lo, hi);
  if (!def) o.spec->default_text.reset();
  return o;
}

Option Option::Number(std::string name, std::string value, std::string help, double lo, double hi, std::optional<double> def,
                      std::string unit) {
  Option o{name, std::move(value), std::move(help)};
  o.spec = ParamSpec::Double(std::move(name), def.value_or(0), std::move(unit), o.help).range(lo, hi);
  if (!def) o.spec->default_text.reset();
  return o;
}

Option Option::Choice(std::string name, std::vector<std::string> choices, std::string help, std::optional<std::string> def) {
  std::string value;
  for (const auto& c : choices) value += (value.empty() ? "" : "|") + c;
  Option o{name, value, std::move(help)};
  o.spec = ParamSpec::String(std::move(name), def.value_or(""), o.help).one_of(std::move(choices));
  if (!def) o.spec->default_text.reset();
  return o;
}

std::int64_t Parsed::integer(const std::string& name, std::int64_t fallback) const {
  auto it = typed.find(name);
  if (it == typed.end()) return fallback;
  if (const auto* i = std::get_if<std::int64_t>(&it->second)) return *i;
  if (const auto* d = std::get_if<double>(&it->second)) return static_cast<std::int64_t>(*d);
  return fallback;
}

double Parsed::number(const std::string& name, double fallback) const {
  auto it = typed.find(name);
  if (it == typed.end()) return fallback;
  if (const auto* d = std::get_if<double>(&it->second)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&it->second)) return static_cast<double>(*i);
  return fallback;
}

std::int64_t env_integer(const char* name, double lo, double hi, std::int64_t fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  std::string why;
  const auto parsed = parse_param(ParamSpec::Int(name, fallback, "", "").range(lo, hi), v, &why);
  if (!parsed) throw std::invalid_argument(std::string("$") + name + " " + why);
  return std::get<std::int64_t>(*parsed);
}

double number_or(const std::string& text, double fallback) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return !text.empty() && end && *end == '\0' ? v : fallback;
}

std::string Parsed::get(const std::string& name, const std::string& fallback) const {
  auto it = options.find(name);
  return it == options.end() ? fallback : it->second;
}

Parsed parse(int argc, char** argv, int first, const std::vector<Option>& options, std::size_t max_positional) {
  Parsed p;
  std::vector<std::string> names;
  for (const auto& o : options) names.push_back(o.name);
  for (int i = first; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help") {
      p.help = true;
      continue;
    }
    if (a.rfind("--", 0) != 0) {
      if (p.positional.size() >= max_positional) {
        p.error = "unexpected argument '" + a + "'";
        return p;
      }
      p.positional.push_back(a);
      continue;
    }
    std::string name = a.substr(2), value;
    const auto eq = name.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) value = name.substr(eq + 1), name = name.substr(0, eq);
    const auto it = std::find_if(options.begin(), options.end(), [&](const Option& o) { return o.name == name; });
    if (it == options.end()) {
      const std::string near = closest(name, names);
      p.error = "unknown option --" + name + (near.empty() ? "" : " (did you mean --" + near + "?)");
      return p;
    }
    if (it->value.empty()) {
      if (inline_value) {
        p.error = "option --" + name + " takes no value";
        return p;
      }
      value = "1";
    } else if (!inline_value) {
      if (i + 1 >= argc) {
        p.error = "option --" + name + " needs a value (" + it->value + ")";
        return p;
      }
      value = argv[++i];
    }
    if (!it->repeatable && p.options.count(name)) {
      p.error = "option --" + name + " given twice";
      return p;
    }
    if (it->spec) {
      std::string why;
      const auto v = parse_param(*it->spec, value, &why);
      if (!v) {
        p.error = "option --" + name + " " + why;
        return p;
      }
      p.typed[name] = *v;
    }
    p.options.emplace(name, value);
  }
  for (const auto& o : options)  // the declared defaults of typed options not given
    if (o.spec && o.spec->default_text && !p.typed.count(o.name))
      if (auto v = parse_param(*o.spec, *o.spec->default_text, nullptr)) p.typed[o.name] = *v;
  return p;
}

Parsed parse_or_exit(int argc, char** argv, const std::string& program, const std::vector<Option>& options, std::size_t max_positional,
                     const std::string& positional) {
  Parsed p = parse(argc, argv, 1, options, max_positional);
  if (p.help) {
    std::fputs(usage(program, options, positional).c_str(), stdout);
    std::exit(0);
  }
  if (!p.error.empty()) {
    std::fprintf(stderr, "%s: %s\n%s", program.c_str(), p.error.c_str(), usage(program, options, positional).c_str());
    std::exit(64);
  }
  return p;
}

std::string usage(const std::string& program, const std::vector<Option>& options, const std::string& positional) {
  std::string line = "usage: " + program + (positional.empty() ? "" : " " + positional);
  std::string help;
  for (const auto& o : options) {
    line += " [--" + o.name + (o.value.empty() ? "" : " " + o.value) + "]" + (o.repeatable ? "..." : "");
    std::string left = "  --" + o.name + (o.value.empty() ? "" : " " + o.value);
    left.resize(std::max<std::size_t>(left.size() + 2, 30), ' ');
    help += left + o.help + typed_note(o) + "\n";
  }
  return line + " [--help]\n" + help;
}

}  // namespace sm::cli
