// Reading plugin parameters against their schema (see params.hpp).
#include "pdlab/params.hpp"

#include <fmt/core.h>
#include <toml++/toml.h>

#include "pdlab/error.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {

const char* kind_name(ParamSpec::Kind k) {
  switch (k) {
    case ParamSpec::Kind::Real: return "real";
    case ParamSpec::Kind::Integer: return "integer";
    case ParamSpec::Kind::Bool: return "bool";
    case ParamSpec::Kind::String: return "string";
  }
  return "?";
}

double ParamValues::real(const std::string& name) const { return numbers.at(name); }
long ParamValues::integer(const std::string& name) const { return static_cast<long>(numbers.at(name)); }
bool ParamValues::boolean(const std::string& name) const { return numbers.at(name) != 0; }
const std::string& ParamValues::string(const std::string& name) const { return strings.at(name); }
bool ParamValues::has(const std::string& name) const {
  return numbers.count(name) != 0 || strings.count(name) != 0;
}

ParamValues read_params(Section& s, const std::vector<ParamSpec>& specs) {
  ParamValues out;
  for (const auto& p : specs) {
    if (!s.has(p.name) && !p.default_value) s.fail(p.name, fmt::format("missing required parameter ({})", p.doc));
    if (p.kind == ParamSpec::Kind::String) {
      std::optional<std::string> def = p.default_value;
      out.strings[p.name] = p.choices.empty() ? s.string(p.name, def) : s.choice(p.name, p.choices, def);
      continue;
    }
    double v = 0;
    if (!s.has(p.name)) {
      s.allow(p.name);
      auto parsed = toml::parse("v = " + *p.default_value);
      v = p.kind == ParamSpec::Kind::Bool ? (*parsed["v"].value<bool>() ? 1.0 : 0.0)
                                          : *parsed["v"].value<double>();
    } else if (p.kind == ParamSpec::Kind::Real) {
      v = s.real(p.name);
    } else if (p.kind == ParamSpec::Kind::Integer) {
      v = static_cast<double>(s.integer(p.name));
    } else {
      v = s.boolean(p.name) ? 1.0 : 0.0;
    }
    if ((p.min && (p.min_exclusive ? v <= *p.min : v < *p.min)) || (p.max && v > *p.max))
      s.fail(p.name, fmt::format("expected a value in {}{}, {}{}, got {}", p.min && p.min_exclusive ? "(" : "[",
                                 p.min ? fmt::format("{}", *p.min) : "-inf",
                                 p.max ? fmt::format("{}]", *p.max) : "inf)",
                                 p.unit.empty() || p.unit == "1" ? "" : " " + p.unit, v));
    out.numbers[p.name] = v;
  }
  s.finish();
  return out;
}

ParamValues default_params(const std::vector<ParamSpec>& specs) {
  Section empty(nullptr, "", "<defaults>");
  return read_params(empty, specs);
}

}  // namespace pdlab
