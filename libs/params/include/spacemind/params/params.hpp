// Typed component parameters: declared with type, default, unit and range; parsed from deployment
// text with errors that say what to write instead.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace sm {

enum class ParamType { Bool, Int, Double, String };
const char* to_string(ParamType type);

using ParamValue = std::variant<bool, std::int64_t, double, std::string>;
std::string to_text(const ParamValue& value);

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::String;
  std::optional<std::string> default_text;  // no default: the deployment must set it
  std::string unit;                         // "s", "Hz", "m", "deg", "" for none
  std::string description;
  std::optional<double> min, max;    // numeric range, inclusive
  std::vector<std::string> choices;  // allowed values for strings, empty = any
  bool runtime = true;               // may be changed with set_param while running

  // Builders, so component declarations read as a table.
  static ParamSpec Bool(std::string name, bool def, std::string description);
  static ParamSpec Int(std::string name, std::int64_t def, std::string unit, std::string description);
  static ParamSpec Double(std::string name, double def, std::string unit, std::string description);
  static ParamSpec String(std::string name, std::string def, std::string description);
  static ParamSpec Required(std::string name, ParamType type, std::string unit, std::string description);
  ParamSpec& range(double lo, double hi) {
    min = lo;
    max = hi;
    return *this;
  }
  ParamSpec& one_of(std::vector<std::string> c) {
    choices = std::move(c);
    return *this;
  }
  ParamSpec& fixed() {
    runtime = false;
    return *this;
  }
};

// Parses text for spec. On error returns nullopt and sets *error to a message such as
// "expects a number in Hz between 0.1 and 100, got 'fast'".
std::optional<ParamValue> parse_param(const ParamSpec& spec, const std::string& text, std::string* error);

class Params {
 public:
  Params() = default;
  explicit Params(std::vector<ParamSpec> specs) : specs_(std::move(specs)) {}

  // Sets every value from text (missing ones from defaults). Returns the errors, one per bad param,
  // each starting with the param name. Unknown names are errors too.
  std::vector<std::string> load(const std::map<std::string, std::string>& text);
  // Sets one value at run time. Returns an error message or empty on success.
  std::string set(const std::string& name, const std::string& text);

  bool get_bool(const std::string& name) const;
  std::int64_t get_int(const std::string& name) const;
  double get_double(const std::string& name) const;
  const std::string& get_string(const std::string& name) const;
  const ParamValue& value(const std::string& name) const;
  const ParamSpec* spec(const std::string& name) const;
  const std::vector<ParamSpec>& specs() const { return specs_; }

 private:
  std::vector<ParamSpec> specs_;
  std::map<std::string, ParamValue> values_;
};

}  // namespace sm
