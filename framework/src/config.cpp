// Experiment file -> ExperimentConfig, every value checked where it is read (config.hpp).
#include "pdlab/config.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/core.h>
#include <fmt/ranges.h>

#include "pdlab/cloud_neighbors.hpp"
#include "pdlab/error.hpp"
#include "pdlab/fields.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {

// ---------------------------------------------------------------- histories
double History::factor(double t) const {
  if (points.empty()) return 1.0;
  if (t <= points.front()[0]) return points.front()[1];
  for (size_t k = 1; k < points.size(); ++k) {
    if (t <= points[k][0]) {
      const auto& a = points[k - 1];
      const auto& b = points[k];
      const double span = b[0] - a[0];
      if (span <= 0) return b[1];
      return a[1] + (b[1] - a[1]) * (t - a[0]) / span;
    }
  }
  return points.back()[1];
}

double History::integral(double t) const {
  if (points.empty()) return t;
  double sum = 0, t0 = 0, f0 = points.front()[1];
  for (const auto& p : points) {  // constant before the first point, linear between, constant after
    const double t1 = std::min(p[0], t);
    if (t1 > t0) sum += 0.5 * (f0 + factor(t1)) * (t1 - t0), t0 = t1, f0 = factor(t1);
    if (p[0] >= t) return sum;
    t0 = std::max(t0, p[0]), f0 = p[1];
  }
  return sum + (t > t0 ? f0 * (t - t0) : 0.0);
}

std::vector<double> History::corners() const {
  std::vector<double> out;
  for (const auto& p : points)
    if (p[0] > 0) out.push_back(p[0]);
  return out;
}

double History::rate(double t) const {
  if (points.size() < 2) return 0.0;
  for (size_t k = 1; k < points.size(); ++k) {
    if (t >= points[k - 1][0] && t < points[k][0]) {
      const double span = points[k][0] - points[k - 1][0];
      return span > 0 ? (points[k][1] - points[k - 1][1]) / span : 0.0;
    }
  }
  return 0.0;
}

// ---------------------------------------------------------------- overrides
static std::vector<std::string> split_dots(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == '.') out.push_back(cur), cur.clear();
    else cur += c;
  }
  out.push_back(cur);
  return out;
}

void apply_override(toml::table& root, const std::string& assignment, const std::string& file) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(file, 0, assignment, "--set expects key=value (e.g. discretization.dx=1e-3)");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + text);
  } catch (const toml::parse_error&) {
    parsed.insert_or_assign("v", text);  // a bare word: take it as a string
  }
  toml::node* value = parsed.get("v");
  auto parts = split_dots(key);
  toml::table* t = &root;
  for (size_t p = 0; p < parts.size(); ++p) {
    std::string name = parts[p];
    std::optional<size_t> index;
    if (auto br = name.find('['); br != std::string::npos && name.back() == ']') {
      try {
        index = std::stoul(name.substr(br + 1, name.size() - br - 2));
      } catch (...) {
        throw InputError(file, 0, key, "--set: bad array index");
      }
      name = name.substr(0, br);
    }
    if (name.empty()) throw InputError(file, 0, key, "--set: empty key component");
    const bool last = p + 1 == parts.size();
    if (index) {
      toml::array* arr = t->get_as<toml::array>(name);
      if (!arr || *index >= arr->size())
        throw InputError(file, 0, key, fmt::format("--set: no element {} in '{}'", *index, name));
      if (last) {
        arr->replace(arr->begin() + static_cast<long>(*index), *value);
        return;
      }
      t = (*arr)[*index].as_table();
      if (!t) throw InputError(file, 0, key, fmt::format("--set: '{}[{}]' is not a table", name, *index));
      continue;
    }
    if (last) {
      t->insert_or_assign(name, *value);
      return;
    }
    toml::node* next = t->get(name);
    if (!next) {
      t->insert_or_assign(name, toml::table{});
      next = t->get(name);
    }
    if (!next->is_table()) throw InputError(file, 0, key, fmt::format("--set: '{}' is not a table", name));
    t = next->as_table();
  }
}

// ---------------------------------------------------------------- plugins
template <class Base>
static const PluginInfo<Base>& plugin(Section& s, const std::string& key, const std::string& name) {
  const auto& reg = Registry<Base>::instance();
  const PluginInfo<Base>* info = reg.find(name);
  if (!info) {
    std::string hint = suggest(name, reg.names());
    s.fail(key, fmt::format("unknown {} plugin \"{}\"{}; known: {} (a plugin library from outside the tree is "
                            "loaded with --plugin FILE or PDLAB_PLUGIN_PATH)",
                            family_name(static_cast<Base*>(nullptr)), name,
                            hint.empty() ? "" : fmt::format(" (did you mean \"{}\"?)", hint), fmt::join(reg.names(), ", ")));
  }
  return *info;
}

// A plugin's parameters: the table [<section>.<name>] inside the section that chose it, the
// section param_section() names for its family (`pdlab describe` prints the same), checked by
// the plugin's own check against the configuration read so far, where it has one.
template <class Base>
static ParamValues plugin_params(Section& parent, const std::string& key, const std::string& name,
                                 const ExperimentConfig& c) {
  if (parent.path() != param_section(static_cast<Base*>(nullptr)))
    throw std::logic_error(fmt::format("{} plugins are read from [{}], not [{}]", family_name(static_cast<Base*>(nullptr)),
                                       param_section(static_cast<Base*>(nullptr)), parent.path()));
  const auto& info = plugin<Base>(parent, key, name);
  Section table = parent.sub(name);
  ParamValues v = read_params(table, info.params);
  if (info.check) info.check(v, c, table);
  return v;
}

// ---------------------------------------------------------------- sections
static PropsSpec read_props(Section& s) {
  PropsSpec p;
  p.E = s.positive("E", std::nullopt, "a positive modulus in Pa");
  p.rho = s.positive("rho", std::nullopt, "a positive density in kg/m^3");
  p.G0 = s.opt_positive("G0", "a positive fracture energy in J/m^2");
  p.K_IC = s.opt_positive("K_IC", "a positive fracture toughness in Pa*sqrt(m)");
  if (p.G0 && p.K_IC) s.fail("K_IC", "conflicts with G0: give one of G0 or K_IC");
  if (!p.G0 && !p.K_IC) s.fail("G0", "missing: give one of G0 (J/m^2) or K_IC (Pa*sqrt(m))");
  return p;
}

static Box read_box(Section& s, const std::string& key, const ExperimentConfig& c) {
  auto p = s.pairs(key);
  if (p.size() != 2) s.fail(key, "expected [[x0, y0], [x1, y1]] in m");
  Box b{p[0][0], p[0][1], p[1][0], p[1][1]};
  if (!(b.x1 >= b.x0 && b.y1 >= b.y0)) s.fail(key, "expected x0 <= x1 and y0 <= y1");
  const Box& g = c.geometry.bounds;
  const double tol = 1e-9 * std::max(g.x1 - g.x0, g.y1 - g.y0);
  if (b.x1 < g.x0 - tol || b.y1 < g.y0 - tol || b.x0 > g.x1 + tol || b.y0 > g.y1 + tol)
    s.fail(key, fmt::format("box lies outside the plate [{}, {}] x [{}, {}] m", g.x0, g.x1, g.y0, g.y1));
  return b;
}

static void check_inside(Section& s, const std::string& key, const std::array<double, 2>& p,
                         const ExperimentConfig& c) {
  const Box& g = c.geometry.bounds;
  const double tol = 1e-9 * std::max(g.x1 - g.x0, g.y1 - g.y0);
  if (p[0] < g.x0 - tol || p[0] > g.x1 + tol || p[1] < g.y0 - tol || p[1] > g.y1 + tol)
    s.fail(key, fmt::format("expected a point inside the plate [{}, {}] x [{}, {}] m, got [{}, {}]", g.x0, g.x1, g.y0,
                            g.y1, p[0], p[1]));
}

// ---------------------------------------------------------------- the file, one reader per section
// The top-level sections, in the order they are read (and listed when a name is unknown).
static const std::vector<std::string>& top_level_sections() {
  static const std::vector<std::string> s = {"experiment", "geometry", "discretization", "region", "material", "model",
                                             "crack", "no_fail", "load", "time", "output", "probe", "observer"};
  return s;
}

static void read_experiment(Section& top, ExperimentConfig& c) {
  Section s = top.sub("experiment", true);
  c.experiment.name = s.string("name");
  if (c.experiment.name.empty() || c.experiment.name.find_first_of("/\\ \t") != std::string::npos)
    s.fail("name", "expected a non-empty name without spaces or slashes (it names the output folder)");
  c.experiment.title = s.string("title", "");
  c.experiment.source = s.string("source", "");
  c.experiment.assumptions = s.strings("assumptions", std::vector<std::string>{});
  s.finish();
}

// A shape table: `shape` names the plugin (rectangle by default), the table's other keys (less
// those in `others`, read by the caller) are its parameters, checked by the plugin.
static ShapeSpec read_shape(Section& s, const ExperimentConfig& c, const std::vector<std::string>& others) {
  ShapeSpec sp;
  sp.line = s.line();
  const auto& reg = Registry<Shape>::instance();
  sp.kind = s.choice("shape", reg.names(), "rectangle");
  for (const auto& k : others) s.allow(k);
  const auto& info = *reg.find(sp.kind);
  sp.params = read_params(s, info.params);
  if (info.check) info.check(sp.params, c, s);
  return sp;
}

// [geometry] shape = "mesh" or "points": the points of a Gmsh file or a point file (file, relative
// to the experiment file), read here so that every later table is checked against them: boxes and
// points against the box their cells span, region names against the file's named sets.
static void read_point_body(Section& s, ExperimentConfig& c, const std::string& kind) {
  for (const char* k : {"add", "subtract"})
    if (s.has(k)) s.fail(k, fmt::format("expected no [[geometry.{}]] tables with shape = \"{}\" (they combine lattice shapes)", k, kind));
  c.geometry.shape = kind;
  c.geometry.body.kind = kind, c.geometry.body.line = s.line();
  c.geometry.file = s.string("file");
  if (c.geometry.file.empty()) s.fail("file", fmt::format("expected the path of the {} file", kind == "mesh" ? "Gmsh .geo or .msh" : "point (.csv, .h5)"));
  namespace fs = std::filesystem;
  fs::path path(c.geometry.file);
  if (path.is_relative()) path = fs::path(c.file).parent_path() / path;
  // The resolved configuration (config.resolved.toml, which a resume reads from the output folder)
  // names the file by its absolute path.
  if (auto* g = c.raw["geometry"].as_table()) g->insert_or_assign("file", fs::absolute(path).lexically_normal().string());
  PointCloud cloud;
  try {
    cloud = kind == "mesh" ? read_mesh(path.string()) : read_points(path.string());
  } catch (const InputError& e) {
    s.fail("file", e.line() ? fmt::format("{}:{}: {}", e.file(), e.line(), e.message()) : fmt::format("{}: {}", e.file(), e.message()));
  } catch (const std::exception& e) {  // a reader that could not run at all (the Gmsh module not loadable)
    s.fail("file", fmt::format("{}: {}", path.string(), e.what()));
  }
  // Every region of the file is a named set too (a point file's region column; a mesh's "body").
  for (size_t r = 0; r < cloud.region_names.size(); ++r) {
    if (cloud.set(cloud.region_names[r])) continue;
    PointSet set{cloud.region_names[r], 2, {}, 0};
    for (size_t k = 0; k < cloud.size(); ++k)
      if (cloud.region[k] == static_cast<int32_t>(r)) set.points.push_back(static_cast<uint32_t>(k));
    cloud.sets.push_back(std::move(set));
  }
  std::vector<uint32_t> order = hilbert_order(cloud.x, cloud.y);
  auto ordered = std::make_shared<PointCloud>(permuted(cloud, order));
  Box b{INFINITY, INFINITY, -INFINITY, -INFINITY};
  for (size_t k = 0; k < ordered->size(); ++k) {
    const double h = 0.5 * std::sqrt(ordered->area[k]);
    b = {std::min(b.x0, ordered->x[k] - h), std::min(b.y0, ordered->y[k] - h), std::max(b.x1, ordered->x[k] + h),
         std::max(b.y1, ordered->y[k] + h)};
  }
  c.geometry.bounds = b;
  c.geometry.length = b.x1 - b.x0, c.geometry.width = b.y1 - b.y0;
  c.geometry.cloud = std::move(ordered);
}

// [geometry]: the body's shape, its thickness, and its [[geometry.add]] / [[geometry.subtract]]
// tables, applied in file order; or a point set's file.
static void read_geometry(Section& top, ExperimentConfig& c) {
  Section s = top.sub("geometry", true);
  c.geometry.thickness = s.positive("thickness", 1.0, "a positive thickness in m");
  if (s.has("shape")) {
    const std::string kind = s.string("shape");
    if (kind == "mesh" || kind == "points") {
      read_point_body(s, c, kind);
      s.finish();
      return;
    }
  }
  s.allow("file");
  if (s.has("file")) s.fail("file", "expected shape = \"mesh\" or \"points\" with a file (a lattice shape takes no file)");
  std::vector<std::pair<bool, Section>> ops;
  for (auto& t : s.array_of_tables("add")) ops.emplace_back(true, t);
  for (auto& t : s.array_of_tables("subtract")) ops.emplace_back(false, t);
  if (ops.size() > 1000) s.fail("add", fmt::format("expected at most 1000 add and subtract tables, got {}", ops.size()));
  c.geometry.body = read_shape(s, c, {"thickness", "add", "subtract"});
  c.geometry.shape = c.geometry.body.kind;
  std::stable_sort(ops.begin(), ops.end(), [](const auto& a, const auto& b) { return a.second.line() < b.second.line(); });
  for (auto& [add, t] : ops) c.geometry.ops.emplace_back(add, read_shape(t, c, {}));
  const Body body(c);
  c.geometry.bounds = body.bounds();
  const Box& b = c.geometry.bounds;
  if (c.geometry.plain()) {
    c.geometry.length = c.geometry.body.params.real("length"), c.geometry.width = c.geometry.body.params.real("width");
  } else {
    c.geometry.length = b.x1 - b.x0, c.geometry.width = b.y1 - b.y0;
  }
  if (!(c.geometry.length > 0 && c.geometry.width > 0) || !std::isfinite(c.geometry.length + c.geometry.width))
    s.fail("shape", "expected a body of positive, finite extent in x and y");
}

// [[region]] tables: a unique name and a shape, for loads, [[no_fail]] and materials to select by.
static void read_regions(Section& top, ExperimentConfig& c) {
  for (auto& s : top.array_of_tables("region")) {
    RegionSpec r;
    r.line = s.line();
    r.name = s.string("name");
    if (r.name.empty()) s.fail("name", "expected a non-empty region name");
    for (const auto& q : c.regions)
      if (q.name == r.name) s.fail("name", fmt::format("a region named \"{}\" is defined already (line {})", r.name, q.line));
    if (c.geometry.cloud && c.geometry.cloud->set(r.name))
      s.fail("name", fmt::format("the {} file {} names a set \"{}\" already (expected a name of its own)", c.geometry.shape,
                                 c.geometry.file, r.name));
    r.shape = read_shape(s, c, {"name"});
    c.regions.push_back(std::move(r));
  }
}

// A region = "name" key: the name of a [[region]] defined in the file, or of a set of the body's
// mesh or point file (a Gmsh physical group; a point file's region names).
static std::string region_name(Section& s, const ExperimentConfig& c) {
  const std::string name = s.string("region");
  std::vector<std::string> names;
  for (const auto& r : c.regions) names.push_back(r.name);
  if (c.geometry.cloud)
    for (const auto& q : c.geometry.cloud->sets) names.push_back(q.name);
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    const std::string hint = suggest(name, names);
    s.fail("region", fmt::format("no [[region]]{} is named \"{}\"{}; defined: {}",
                                 c.geometry.cloud ? fmt::format(" or set of {}", c.geometry.file) : std::string(), name,
                                 hint.empty() ? "" : fmt::format(" (did you mean \"{}\"?)", hint),
                                 names.empty() ? "none" : fmt::format("{}", fmt::join(names, ", "))));
  }
  return name;
}

// The grid against the plate, and the memory it would take, before anything is allocated.
static void check_grid(Section& s, const ExperimentConfig& c, bool has_m) {
  const double dx = c.discretization.dx;
  if (!c.geometry.from_points() && dx > std::min(c.geometry.length, c.geometry.width) / 2)
    s.fail("dx", fmt::format("expected at most half the plate's smaller side ({} m), got {}",
                             std::min(c.geometry.length, c.geometry.width) / 2, dx));
  if (c.discretization.horizon > std::min(c.geometry.length, c.geometry.width))
    s.fail(has_m ? "m" : "horizon",
           fmt::format("horizon {} m is larger than the plate's smaller side {} m", c.discretization.horizon,
                       std::min(c.geometry.length, c.geometry.width)));
  // Memory estimate before anything is allocated: ~ pi (d/dx + 1/2)^2 bonds per point.
  const bool cloud = c.geometry.from_points();
  const double nx = cloud ? static_cast<double>(c.geometry.cloud->size()) : std::round(c.geometry.length / dx);
  const double ny = cloud ? 1.0 : std::round(c.geometry.width / dx);
  const double md = c.discretization.horizon / dx + 0.5;
  const double bytes = nx * ny * (3.14159265358979 * md * md * 80.0 + 200.0);
  const double limit = 16.0 * 1024 * 1024 * 1024;  // a 24 GiB machine keeps headroom for output
  if (bytes > limit && cloud)
    s.fail(c.discretization.m ? "m" : "horizon",
           fmt::format("point set too large: {:.0f} points with this horizon need about {:.1f} GiB, more than the {:.0f} GiB "
                       "allowed; use a smaller horizon or a coarser mesh", nx, bytes / (1024.0 * 1024 * 1024),
                       limit / (1024.0 * 1024 * 1024)));
  if (bytes > limit)
    s.fail("dx", fmt::format("grid too large: {:.0f} x {:.0f} points need about {:.1f} GiB, more than the "
                             "{:.0f} GiB allowed; use a coarser dx", nx, ny, bytes / (1024.0 * 1024 * 1024),
                             limit / (1024.0 * 1024 * 1024)));
}

static void read_discretization(Section& top, ExperimentConfig& c) {
  Section s = top.sub("discretization", true);
  if (c.geometry.from_points()) {  // the spacing is the points' own: their mean, sqrt(area / points)
    if (s.has("dx"))
      s.fail("dx", fmt::format("expected no dx with shape = \"{}\" (the spacing is the points' own; give horizon in m, "
                               "or m for m x their mean spacing)", c.geometry.shape));
    if (s.has("boundary_volume"))
      s.fail("boundary_volume", fmt::format("expected no boundary_volume with shape = \"{}\" (each point's area is the file's)",
                                            c.geometry.shape));
    s.allow("dx");
    c.discretization.dx = summarize(*c.geometry.cloud).mean_size;
  } else {
    c.discretization.dx = s.positive("dx", std::nullopt, "a positive length in m");
  }
  const bool has_m = s.has("m"), has_h = s.has("horizon");
  if (has_m && has_h) s.fail("horizon", "conflicts with m: give exactly one of m or horizon");
  if (!has_m && !has_h) s.fail("m", "missing: give exactly one of m (horizon / dx) or horizon (m)");
  if (has_m) {
    c.discretization.m = s.integer("m");
    s.allow("horizon");
    if (*c.discretization.m < 1) s.fail("m", fmt::format("expected an integer >= 1, got {}", *c.discretization.m));
    c.discretization.horizon = static_cast<double>(*c.discretization.m) * c.discretization.dx;
  } else {
    s.allow("m");
    c.discretization.horizon = s.positive("horizon", std::nullopt, "a positive length in m");
    if (c.discretization.horizon < c.discretization.dx * (1 - 1e-12))
      s.fail("horizon", fmt::format("expected a horizon of at least one grid spacing ({} m), got {}",
                                    c.discretization.dx, c.discretization.horizon));
  }
  c.discretization.partial_volume = s.boolean("partial_volume", true);
  c.discretization.cut_volume = s.choice("boundary_volume", {"full", "cut"}, "full") == "cut";
  check_grid(s, c, has_m);
  s.finish();
}

// A material's law and values: `gradient` (a gradient plugin, its parameters in the table
// [<section>.<name>]) and either E, rho, G0/K_IC directly (homogeneous) or [from] and [to] along `axis`.
struct LawSpec {
  std::string gradient, axis = "y";
  PropsSpec from, to;
  ParamValues params;
};
static LawSpec read_law(Section& s, const ExperimentConfig& c) {
  LawSpec m;
  m.gradient = s.string("gradient");
  if (s.path() == "material") {
    m.params = plugin_params<GradientLaw>(s, "gradient", m.gradient, c);
  } else {  // a [[material.region]] table: the law's parameters in its own sub-table
    const auto& info = plugin<GradientLaw>(s, "gradient", m.gradient);
    Section table = s.sub(m.gradient);
    m.params = read_params(table, info.params);
    if (info.check) info.check(m.params, c, table);
  }
  if (m.gradient == "homogeneous") {
    m.from = m.to = read_props(s);
    s.allow("axis");
    s.allow("from");
    s.allow("to");
    if (s.has("from") || s.has("to")) s.fail(s.has("from") ? "from" : "to", "a homogeneous material takes E, rho and G0 or K_IC directly, not from/to tables");
  } else {
    m.axis = s.choice("axis", {"x", "y"}, "y");
    Section from = s.sub("from", true);
    m.from = read_props(from);
    from.finish();
    Section to = s.sub("to", true);
    m.to = read_props(to);
    to.finish();
    if (m.from.G0.has_value() != m.to.G0.has_value())
      to.fail(m.from.G0 ? "G0" : "K_IC", "give the same one of G0 or K_IC at both ends");
    for (const char* k : {"E", "rho", "G0", "K_IC"}) s.allow(k);
    for (const char* k : {"E", "rho", "G0", "K_IC"})
      if (s.has(k)) s.fail(k, "a graded material takes its values in [material.from] and [material.to]");
  }
  return m;
}

// [material] and its [[material.region]] tables (a region's own law, graded over the region's
// bounding box; later tables win where regions overlap).
static void read_material(Section& top, ExperimentConfig& c) {
  Section s = top.sub("material", true);
  s.allow("region");
  LawSpec m = read_law(s, c);
  c.material.gradient = m.gradient, c.material.axis = m.axis, c.material.from = m.from, c.material.to = m.to;
  c.material.params = std::move(m.params);
  for (auto& t : s.array_of_tables("region")) {
    ExperimentConfig::MaterialRegion r;
    r.line = t.line();
    r.region = region_name(t, c);
    LawSpec l = read_law(t, c);
    r.gradient = l.gradient, r.axis = l.axis, r.from = l.from, r.to = l.to, r.params = std::move(l.params);
    t.finish();
    c.material.regions.push_back(std::move(r));
  }
  s.finish();
}

// [model] is optional: every key has a default (bond_based, conical, composite_weighted, fracture on).
static void read_model(Section& top, ExperimentConfig& c) {
  Section s = top.sub("model");
  c.model.rhs = s.string("rhs", "bond_based");
  c.model.rhs_params = plugin_params<RightHandSide>(s, "rhs", c.model.rhs, c);
  c.model.micromodulus = s.string("micromodulus", "conical");
  c.model.micromodulus_params = plugin_params<MicromodulusKernel>(s, "micromodulus", c.model.micromodulus, c);
  c.model.bond = s.string("bond", "composite_weighted");
  c.model.bond_params = plugin_params<BondRule>(s, "bond", c.model.bond, c);
  c.model.failure = s.string("failure", "critical_stretch");
  c.model.failure_params = plugin_params<BondFailure>(s, "failure", c.model.failure, c);
  c.model.fracture = s.boolean("fracture", true);
  s.finish();
}

static void read_cracks(Section& top, ExperimentConfig& c) {
  for (auto& s : top.array_of_tables("crack")) {
    CrackSpec k;
    k.line = s.line();
    auto a = s.vec("from", 2), b = s.vec("to", 2);
    k.from = {a[0], a[1]};
    k.to = {b[0], b[1]};
    check_inside(s, "from", k.from, c);
    check_inside(s, "to", k.to, c);
    if (k.from == k.to) s.fail("to", "expected a crack of non-zero length");
    s.finish();
    c.cracks.push_back(k);
  }
  for (auto& s : top.array_of_tables("no_fail")) {
    Selector sel;
    if (s.has("region")) {
      if (s.has("box")) s.fail("box", "conflicts with region: give one of box or region");
      sel.region = region_name(s, c);
    } else {
      sel.box = read_box(s, "box", c);
    }
    s.finish();
    c.no_fail.push_back(sel);
  }
}

// region = "name" in a [[load]] table: the load selects the region's points (a traction: the body's
// boundary points in it) instead of its box or edge, whose keys it then may not take; their
// specs get a placeholder default the plugin ignores (load_helpers.hpp).
static void region_selection(Section& s, const ExperimentConfig& c, LoadSpec& l, std::vector<ParamSpec>& specs) {
  bool selects = false;
  for (auto& p : specs) {
    if (p.name != "box" && p.name != "edge" && p.name != "span") continue;
    if (s.has(p.name)) s.fail(p.name, "conflicts with region: give one of region or " + p.name);
    if (p.name == "box") p.default_value = "[[0.0, 0.0], [0.0, 0.0]]", selects = true;
    if (p.name == "edge") p.default_value = p.choices.empty() ? std::string("top") : p.choices[0], selects = true;
  }
  if (!selects) s.fail("region", fmt::format("kind = \"{}\" takes no box or edge that a region could stand for", l.kind));
  l.region = region_name(s, c);
  l.lines["region"] = s.line_of("region");
}

// [[load]] tables: `kind` names a load plugin, the table's other keys are its parameters. A key
// another kind takes is named as such (a traction's `box` is a velocity load's key).
static void read_loads(Section& top, ExperimentConfig& c) {
  const auto& reg = Registry<Load>::instance();
  for (auto& s : top.array_of_tables("load")) {
    LoadSpec l;
    l.line = s.line();
    l.kind = s.string("kind");
    const auto& info = plugin<Load>(s, "kind", l.kind);
    std::vector<ParamSpec> specs = info.params;
    if (s.has("region")) region_selection(s, c, l, specs);
    const auto takes = [](const PluginInfo<Load>& i, const std::string& k) {
      return std::any_of(i.params.begin(), i.params.end(), [&](const ParamSpec& p) { return p.name == k; });
    };
    for (const auto& k : s.keys()) {
      if (k == "kind" || k == "region" || takes(info, k)) continue;
      std::vector<std::string> kinds;  // the kinds that take k (only the one named k, if there is one)
      for (const auto& [other, oi] : reg.entries())
        if (takes(oi, k)) kinds.push_back("\"" + other + "\"");
      if (reg.contains(k) && takes(*reg.find(k), k)) kinds = {"\"" + k + "\""};
      if (!kinds.empty())
        s.fail(k, fmt::format("belongs to kind = {}{}, not \"{}\"", kinds[0],
                              kinds.size() > 1 ? fmt::format(" (or {})", fmt::join(kinds.begin() + 1, kinds.end(), ", ")) : "",
                              l.kind));
    }
    for (const auto& p : info.params)
      if (s.has(p.name)) l.lines[p.name] = s.line_of(p.name);
    l.params = read_params(s, specs);
    if (info.check) info.check(l.params, c, s);
    c.loads.push_back(std::move(l));
  }
}

static void read_time(Section& top, ExperimentConfig& c) {
  Section s = top.sub("time", true);
  c.time.integrator = s.string("integrator", "velocity_verlet");
  c.time.params = plugin_params<Integrator>(s, "integrator", c.time.integrator, c);
  c.time.end = s.positive("end", std::nullopt, "a positive end time in s");
  c.time.dt = s.opt_positive("dt", "a positive time step in s");
  c.time.dt_line = s.line_of("dt");
  c.time.safety = s.opt_positive("safety", "a positive fraction of the stable step");
  if (c.time.dt && c.time.safety) s.fail("safety", "conflicts with dt: give one of dt or safety");
  // A quasi-static run (Integrator::quasi_static) takes no time step: where neither is given, the
  // run's reported dt is the stable estimate.
  bool equilibria = false;
  try {  // a factory that refuses its parameters says so where the run builds it, as before
    equilibria = Registry<Integrator>::instance().find(c.time.integrator)->make(c.time.params)->quasi_static();
  } catch (const std::exception&) {
  }
  if (!c.time.dt && !c.time.safety && equilibria) c.time.safety = 1.0;
  if (!c.time.dt && !c.time.safety) s.fail("dt", "missing: give one of dt (s) or safety (fraction of the stable step)");
  if (c.time.dt && *c.time.dt > c.time.end) s.fail("dt", fmt::format("expected dt <= end ({} s), got {}", c.time.end, *c.time.dt));
  if (c.time.dt && c.time.end / *c.time.dt > 1e9) s.fail("dt", "more than 1e9 steps: dt is too small for this end time");
  c.time.allow_unstable = s.boolean("allow_unstable", false);
  c.time.energy_bound = s.positive("energy_bound", 10.0, "a positive multiple of the work done by loads");
  // K + U never exceeds the work of the loads plus the initial energy in exact arithmetic, so a
  // bound below 1 would stop every run at its first sample.
  if (c.time.energy_bound < 1)
    s.fail("energy_bound", fmt::format("expected a multiple >= 1 of the work done by loads, got {}", c.time.energy_bound));
  s.finish();
}

// The fields output.fields may name: the framework's and those the right-hand side declares (a
// model made from its parameters, not set up; one its factory refuses declares none here, and
// the System's set-up reports the refusal).
static std::vector<std::string> writable_fields(const ExperimentConfig& c) {
  std::vector<std::string> names = field_names();
  try {
    for (const auto& f : Registry<RightHandSide>::instance().find(c.model.rhs)->make(c.model.rhs_params)->point_fields())
      names.push_back(f.name);
  } catch (const std::exception&) {
  }
  return names;
}

static void read_output(Section& top, ExperimentConfig& c) {
  Section s = top.sub("output");
  c.output.dir = s.string("dir", "");
  c.output.snapshots = s.reals("snapshots", std::vector<double>{});
  for (double t : c.output.snapshots)
    if (t < 0 || t > c.time.end * (1 + 1e-12))
      s.fail("snapshots", fmt::format("expected times in [0, end = {} s], got {}", c.time.end, t));
  std::sort(c.output.snapshots.begin(), c.output.snapshots.end());
  c.output.fields = s.strings("fields", std::vector<std::string>{"damage", "strain_energy_density"});
  const std::vector<std::string> known = writable_fields(c);
  for (const auto& f : c.output.fields)
    if (std::find(known.begin(), known.end(), f) == known.end()) {
      std::string hint = suggest(f, known);
      s.fail("fields", fmt::format("unknown field \"{}\"{}; known: {}", f,
                                   hint.empty() ? "" : fmt::format(" (did you mean \"{}\"?)", hint),
                                   fmt::join(known, ", ")));
    }
  c.output.history_interval = s.positive("history_interval", c.time.end / 150, "a positive interval in s");
  if (c.output.history_interval > c.time.end)
    s.fail("history_interval", fmt::format("expected at most end = {} s", c.time.end));
  c.output.speed_window = s.positive("speed_window", 4 * c.output.history_interval, "a positive time window in s");
  c.output.tip_damage = s.real("tip_damage", 0.35);
  if (!(c.output.tip_damage > 0 && c.output.tip_damage < 1))
    s.fail("tip_damage", fmt::format("expected a damage level in (0, 1), got {}", c.output.tip_damage));
  c.output.plots = s.boolean("plots", true);
  s.finish();
}

// [[probe]] tables: `name` and `kind` (a probe plugin, "arrival" when not given), the table's
// other keys the kind's parameters.
static void read_probes(Section& top, ExperimentConfig& c) {
  for (auto& s : top.array_of_tables("probe")) {
    ProbeSpec p;
    p.line = s.line();
    p.name = s.string("name");
    if (p.name.empty() || p.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_") != std::string::npos)
      s.fail("name", "expected a name of letters, digits and '_'");
    for (const auto& q : c.probes)
      if (q.name == p.name) s.fail("name", fmt::format("duplicate probe name \"{}\"", p.name));
    p.kind = s.string("kind", "arrival");
    const auto& info = plugin<Probe>(s, "kind", p.kind);
    p.params = read_params(s, info.params);
    if (info.check) info.check(p.params, c, s);
    c.probes.push_back(std::move(p));
  }
}

// [observer.<name>] tables: observers added to the run, each with its parameters.
static void read_observers(Section& top, ExperimentConfig& c) {
  Section s = top.sub("observer");
  for (const auto& name : s.keys()) {
    const auto& info = plugin<Observer>(s, name, name);
    Section table = s.sub(name, true);
    ObserverSpec o;
    o.name = name, o.line = table.line();
    o.params = read_params(table, info.params);
    if (info.check) info.check(o.params, c, table);
    c.observers.push_back(std::move(o));
  }
  s.finish();
}

static ExperimentConfig build(const toml::table& root, const std::string& file) {
  register_builtin_plugins();
  ExperimentConfig c;
  c.file = file;
  c.raw = root;
  Section top(&root, "", file, 1);
  // Unknown top-level sections first: a misspelt [materail] whose sub-tables [material.from] and
  // [material.to] are spelt right is the unknown section it is, not a missing key of [material].
  for (const auto& name : top_level_sections()) top.allow(name);
  top.finish();
  read_experiment(top, c);
  read_geometry(top, c);
  read_discretization(top, c);
  read_regions(top, c);
  read_material(top, c);
  read_model(top, c);
  read_cracks(top, c);
  read_loads(top, c);
  read_time(top, c);
  read_output(top, c);
  read_probes(top, c);
  read_observers(top, c);
  return c;
}

ExperimentConfig load_experiment_text(const std::string& text, const std::string& name,
                                      const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw InputError(name, static_cast<int>(e.source().begin.line), "",
                     fmt::format("TOML syntax error: {}", e.description()));
  }
  for (const auto& o : overrides) apply_override(root, o, name);
  return build(root, name);
}

ExperimentConfig load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the experiment file");
  std::stringstream ss;
  ss << in.rdbuf();
  return load_experiment_text(ss.str(), path, overrides);
}

}  // namespace pdlab
