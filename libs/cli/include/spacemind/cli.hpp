// Command-line options for every SpaceMind program and subcommand: each declares the options it
// takes, and anything else is refused with the usage line and, for a near miss, "did you mean".
// A misspelt option must never be ignored (`spacemind run --satelite IBEX` would fly CAPSTONE).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "spacemind/params/params.hpp"

namespace sm::cli {

// One option, declared once: its name, what its value is, its help line and, for a typed one, the
// same kind of spec as a component's params (type, range, unit, choices, default; libs/params): a
// typed value is checked when parsed ("--domain expects an integer between 0 and 232, got 'x'"),
// read with Parsed::integer/number, and its range, unit and default are in the usage. A plain
// Option{name, value, help} is text.
struct Option {
  std::string name;   // without the leading "--"
  std::string value;  // what the value is ("N", "FILE"); empty: a flag without a value
  std::string help;
  bool repeatable = false;                       // may be given more than once (--arg NAME=V ...)
  std::optional<ParamSpec> spec = std::nullopt;  // typed: checked on parse; the default when not given

  static Option Text(std::string name, std::string value, std::string help) { return {std::move(name), std::move(value), std::move(help)}; }
  static Option Flag(std::string name, std::string help) { return {std::move(name), "", std::move(help)}; }
  // An integer in [lo, hi]; def: the value when the option is not given (none: no default).
  static Option Int(std::string name, std::string value, std::string help, double lo, double hi,
                    std::optional<std::int64_t> def = std::nullopt, std::string unit = "");
  static Option Number(std::string name, std::string value, std::string help, double lo, double hi,
                       std::optional<double> def = std::nullopt, std::string unit = "");
  static Option Choice(std::string name, std::vector<std::string> choices, std::string help, std::optional<std::string> def = std::nullopt);
};

struct Parsed {
  std::multimap<std::string, std::string> options;  // flags have the value "1"
  std::vector<std::string> positional;
  std::string error;  // non-empty: what was wrong (the caller prints it with the usage)
  bool help = false;  // --help was given (always accepted): print the usage on stdout, exit 0
  bool has(const std::string& name) const { return options.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  // A typed option's value (checked when parsed): the given one, else its declared default, else
  // fallback. Only for options declared Int/Number.
  std::int64_t integer(const std::string& name, std::int64_t fallback = 0) const;
  double number(const std::string& name, double fallback = 0) const;

  std::map<std::string, ParamValue> typed;  // the typed options given or defaulted, as checked values
};

// argv[first..argc) against the declared options; positional arguments only up to max_positional.
// --help is always accepted (Parsed::help).
Parsed parse(int argc, char** argv, int first, const std::vector<Option>& options, std::size_t max_positional = 0);
// For programs whose options are all they take: parse, and on an error print it with the usage on
// stderr and exit 64; --help (always accepted) prints the usage and exits 0.
Parsed parse_or_exit(int argc, char** argv, const std::string& program, const std::vector<Option>& options, std::size_t max_positional = 0,
                     const std::string& positional = "");
// "usage: PROGRAM [--name VALUE] ..." with one help line per option.
std::string usage(const std::string& program, const std::vector<Option>& options, const std::string& positional = "");

// An environment variable read as an integer in [lo, hi] (e.g. SPACEMIND_DOMAIN_ID); fallback when
// it is unset or empty. Throws std::invalid_argument naming the variable when it holds anything else.
std::int64_t env_integer(const char* name, double lo, double hi, std::int64_t fallback);

// A text that is a whole number (a deployment arg's value, say), else fallback.
double number_or(const std::string& text, double fallback);

// The candidate nearest to a word: a prefix ("rate" for "rate_hz") or a small edit distance; "" when
// none is near. Shared by the option parser and the deployment loader's "did you mean".
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace sm::cli
