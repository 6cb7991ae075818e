// Self-describing plugin parameters (after MOOSE's validParams): a plugin lists its parameters
// once, and that one list drives the input parser, its error messages and `pdlab describe`.
// A plugin's parameters live in a table named after the plugin inside the section that chose it,
// e.g. [material.power_law] exponent = 2, or [time.arkode] method = "...".
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pdlab {

class Section;

struct ParamSpec {
  enum class Kind { Real, Integer, Bool, String };
  std::string name;
  Kind kind = Kind::Real;
  std::optional<std::string> default_value;  // as written in TOML; empty = required
  std::string unit;                          // SI unit, "1" for dimensionless, "" for none
  std::string doc;
  std::optional<double> min, max;            // range for numbers, inclusive unless min_exclusive
  std::vector<std::string> choices;          // allowed strings (empty = any)
  bool min_exclusive = false;                // true: values must exceed min (e.g. an exponent > 0)
};

const char* kind_name(ParamSpec::Kind k);

// Resolved values of one plugin's parameters (defaults applied, types and ranges checked).
class ParamValues {
public:
  double real(const std::string& name) const;
  long integer(const std::string& name) const;
  bool boolean(const std::string& name) const;
  const std::string& string(const std::string& name) const;
  bool has(const std::string& name) const;

  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
};

// Read `section` (which may be absent) against `specs`; unknown keys are errors.
ParamValues read_params(Section& section, const std::vector<ParamSpec>& specs);
// Defaults only (for plugins built in tests or with no table in the file).
ParamValues default_params(const std::vector<ParamSpec>& specs);

}  // namespace pdlab
