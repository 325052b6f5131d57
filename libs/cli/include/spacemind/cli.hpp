// Command-line options for every SpaceMind program and subcommand: each declares the options it
// takes, and anything else is refused with the usage line and, for a near miss, "did you mean".
// A misspelt option must never be ignored (`spacemind run --satelite IBEX` would fly CAPSTONE).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace sm::cli {

struct Option {
  std::string name;          // without the leading "--"
  std::string value;         // what the value is ("N", "FILE"); empty: a flag without a value
  std::string help;
  bool repeatable = false;   // may be given more than once (--arg NAME=V ...)
};

struct Parsed {
  std::multimap<std::string, std::string> options;  // flags have the value "1"
  std::vector<std::string> positional;
  std::string error;                                // non-empty: what was wrong (the caller prints it with the usage)
  bool help = false;                                // --help was given (always accepted): print the usage on stdout, exit 0
  bool has(const std::string& name) const { return options.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
};

// argv[first..argc) against the declared options; positional arguments only up to max_positional.
// --help is always accepted (Parsed::help).
Parsed parse(int argc, char** argv, int first, const std::vector<Option>& options, std::size_t max_positional = 0);
// For programs whose options are all they take: parse, and on an error print it with the usage on
// stderr and exit 64; --help (always accepted) prints the usage and exits 0.
Parsed parse_or_exit(int argc, char** argv, const std::string& program, const std::vector<Option>& options,
                     std::size_t max_positional = 0, const std::string& positional = "");
// "usage: PROGRAM [--name VALUE] ..." with one help line per option.
std::string usage(const std::string& program, const std::vector<Option>& options, const std::string& positional = "");

// The candidate nearest to a word: a prefix ("rate" for "rate_hz") or a small edit distance; "" when
// none is near. Shared by the option parser and the deployment loader's "did you mean".
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace sm::cli
