// Reading plugin parameters against their schema (see params.hpp).
#include "pdlab/params.hpp"

#include <algorithm>

#include <fmt/core.h>
#include <fmt/ranges.h>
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
    case ParamSpec::Kind::Reals: return "reals";
    case ParamSpec::Kind::Pairs: return "pairs";
    case ParamSpec::Kind::Strings: return "strings";
  }
  return "?";
}

double ParamValues::real(const std::string& name) const { return numbers.at(name); }
long ParamValues::integer(const std::string& name) const { return static_cast<long>(numbers.at(name)); }
bool ParamValues::boolean(const std::string& name) const { return numbers.at(name) != 0; }
const std::string& ParamValues::string(const std::string& name) const { return strings.at(name); }
const std::vector<double>& ParamValues::reals(const std::string& name) const { return arrays.at(name); }
const std::vector<std::array<double, 2>>& ParamValues::pairs(const std::string& name) const { return pair_lists.at(name); }
const std::vector<std::string>& ParamValues::string_list(const std::string& name) const { return lists.at(name); }
bool ParamValues::has(const std::string& name) const {
  return numbers.count(name) != 0 || strings.count(name) != 0 || arrays.count(name) != 0 || pair_lists.count(name) != 0 ||
         lists.count(name) != 0;
}

namespace {

std::string range_text(const ParamSpec& p) {
  return fmt::format("{}{}, {}{}", p.min && p.min_exclusive ? "(" : "[", p.min ? fmt::format("{}", *p.min) : "-inf",
                     p.max ? fmt::format("{}]", *p.max) : "inf)", p.unit.empty() || p.unit == "1" ? "" : " " + p.unit);
}
bool out_of_range(const ParamSpec& p, double v) {
  return (p.min && (p.min_exclusive ? v <= *p.min : v < *p.min)) || (p.max && v > *p.max);
}

// The array kinds, from the file or from the default (a TOML literal).
void read_array(Section& s, const ParamSpec& p, ParamValues& out) {
  toml::table def_table;
  Section* from = &s;
  std::optional<Section> def;
  if (!s.has(p.name)) {
    s.allow(p.name);
    def_table = toml::parse("v = " + *p.default_value);
    def.emplace(&def_table, "", "<default of " + p.name + ">");
    from = &*def;
  }
  const std::string key = from == &s ? p.name : "v";
  if (p.kind == ParamSpec::Kind::Strings) {
    auto v = from->strings(key);
    for (const auto& e : v)
      if (!p.choices.empty() && std::find(p.choices.begin(), p.choices.end(), e) == p.choices.end())
        s.fail(p.name, fmt::format("expected each of: {}, got \"{}\"", fmt::join(p.choices, ", "), e));
    out.lists[p.name] = std::move(v);
    return;
  }
  if (p.kind == ParamSpec::Kind::Pairs) {
    std::vector<std::array<double, 2>> v;
    for (const auto& q : from->pairs(key)) v.push_back({q[0], q[1]});
    if (v.size() < p.size) s.fail(p.name, fmt::format("expected at least {} [a, b] pairs, got {}", p.size, v.size()));
    out.pair_lists[p.name] = std::move(v);
    return;
  }
  auto v = p.size ? from->vec(key, p.size) : from->reals(key);
  for (double x : v)
    if (out_of_range(p, x)) s.fail(p.name, fmt::format("expected values in {}, got {}", range_text(p), x));
  out.arrays[p.name] = std::move(v);
}

}  // namespace

ParamValues read_params(Section& s, const std::vector<ParamSpec>& specs) {
  ParamValues out;
  for (const auto& p : specs) {
    if (!p.default_value) s.require(p.name, fmt::format("missing required key ({})", p.doc));
    if (p.kind == ParamSpec::Kind::Reals || p.kind == ParamSpec::Kind::Pairs || p.kind == ParamSpec::Kind::Strings) {
      read_array(s, p, out);
      continue;
    }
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
    if (out_of_range(p, v)) s.fail(p.name, fmt::format("expected a value in {}, got {}", range_text(p), v));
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
