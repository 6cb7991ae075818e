// Pieces the load plugins share (load_helpers.hpp).
#include "pdlab/load_helpers.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "pdlab/error.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {

ParamSpec history_param_spec() {
  return {.name = "history", .kind = ParamSpec::Kind::Pairs, .default_value = "[]", .unit = "s, 1",
          .doc = "[[t, factor], ...]: the load's factor, linear between points, held before the first and after the last "
                 "(none: 1 throughout)"};
}

History history_of(const ParamValues& p) {
  History h;
  if (p.pair_lists.count("history"))
    for (const auto& q : p.pairs("history")) h.points.push_back(q);
  return h;
}

void check_history(const ParamValues& p, Section& s) {
  if (!p.pair_lists.count("history") || !s.has("history")) return;
  const auto& h = p.pairs("history");
  if (h.empty()) s.fail("history", "expected at least one [t, factor] pair");
  for (size_t k = 0; k < h.size(); ++k) {
    if (h[k][0] < 0) s.fail("history", fmt::format("expected times >= 0 s, got {}", h[k][0]));
    if (k > 0 && !(h[k][0] > h[k - 1][0]))
      s.fail("history", fmt::format("expected strictly increasing times, got {} after {}", h[k][0], h[k - 1][0]));
  }
}

Box box_of(const ParamValues& p, const std::string& name) {
  const auto& b = p.pairs(name);
  return {b[0][0], b[0][1], b[1][0], b[1][1]};
}

void check_box(const ParamValues& p, const std::string& name, const ExperimentConfig& c, Section& s) {
  if (!s.has(name)) return;  // a load given a region instead
  if (p.pairs(name).size() != 2) s.fail(name, "expected [[x0, y0], [x1, y1]] in m");
  const Box b = box_of(p, name);
  if (!(b.x1 >= b.x0 && b.y1 >= b.y0)) s.fail(name, "expected x0 <= x1 and y0 <= y1");
  const Box& g = c.geometry.bounds;
  const double tol = 1e-9 * std::max(g.x1 - g.x0, g.y1 - g.y0);
  if (b.x1 < g.x0 - tol || b.y1 < g.y0 - tol || b.x0 > g.x1 + tol || b.y0 > g.y1 + tol)
    s.fail(name, fmt::format("box lies outside the plate [{}, {}] x [{}, {}] m", g.x0, g.x1, g.y0, g.y1));
}

std::vector<uint32_t> points_in_box(const Points& P, const Box& b) {
  std::vector<uint32_t> idx;
  for (size_t i = 0; i < P.n; ++i)
    if (b.contains(P.x[i], P.y[i])) idx.push_back(static_cast<uint32_t>(i));
  return idx;
}

namespace {

// On no lattice: the points within half their spacing of the body's outer extent across their
// own stretch of the edge (docs/experiment-format.md, "edge"): along s (x for top and bottom, y
// for left and right) and outward n (y, -y, x, -x for top, bottom, right, left), point i is in
// the layer where n_i + h_i/2 >= max(n_k + h_k/2 over the points k with |s_k - s_i| <= h_k/2) - h_i/2.
std::vector<uint32_t> cloud_points_on_edge(const Points& P, const std::string& edge, double a, double b) {
  const bool horiz = edge == "top" || edge == "bottom";
  const double sign = edge == "top" || edge == "right" ? 1.0 : -1.0;
  const std::vector<double>& S = horiz ? P.x : P.y;
  const std::vector<double>& N = horiz ? P.y : P.x;
  std::vector<uint32_t> by_s(P.n);
  double hmax = 0, lo = INFINITY, hi = -INFINITY;
  for (size_t k = 0; k < P.n; ++k) {
    by_s[k] = static_cast<uint32_t>(k), hmax = std::max(hmax, P.spacing(k));
    lo = std::min({lo, P.x[k], P.y[k]}), hi = std::max({hi, P.x[k], P.y[k]});
  }
  const double tol = 1e-9 * (hi - lo + hmax);
  std::sort(by_s.begin(), by_s.end(), [&](uint32_t p, uint32_t q) { return S[p] < S[q]; });
  std::vector<uint32_t> idx;
  for (size_t i = 0; i < P.n; ++i) {
    const auto first = std::lower_bound(by_s.begin(), by_s.end(), S[i] - 0.5 * hmax, [&](uint32_t k, double v) { return S[k] < v; });
    double outer = -INFINITY;
    for (auto it = first; it != by_s.end() && S[*it] <= S[i] + 0.5 * hmax; ++it)
      if (std::abs(S[*it] - S[i]) <= 0.5 * P.spacing(*it)) outer = std::max(outer, sign * N[*it] + 0.5 * P.spacing(*it));
    const double h = P.spacing(i);
    if (sign * N[i] + 0.5 * h < outer - 0.5 * h - tol) continue;
    const double along = S[i] - (horiz ? P.x0 : P.y0);  // from the edge's low end
    if (along >= a - tol && along <= b + tol) idx.push_back(static_cast<uint32_t>(i));
  }
  return idx;
}

}  // namespace

std::vector<uint32_t> points_on_edge(const Points& P, const std::string& edge, double a, double b) {
  if (!P.on_lattice) return cloud_points_on_edge(P, edge, a, b);
  const double tol = 1e-9 * std::max(P.nx * P.dx, P.ny * P.dx);
  const bool horiz = edge == "top" || edge == "bottom";
  // The outermost point of each lattice column (top, bottom) or row (left, right): on the full
  // grid the outer row or column.
  std::vector<long> outer(static_cast<size_t>(horiz ? P.nx : P.ny), -1);
  for (size_t i = 0; i < P.n; ++i) {
    const int ii = P.col(i), jj = P.row(i);
    long& o = outer[static_cast<size_t>(horiz ? ii : jj)];
    const bool further = o < 0 || (edge == "top" && jj > P.row(static_cast<size_t>(o))) ||
                         (edge == "bottom" && jj < P.row(static_cast<size_t>(o))) ||
                         (edge == "right" && ii > P.col(static_cast<size_t>(o))) ||
                         (edge == "left" && ii < P.col(static_cast<size_t>(o)));
    if (further) o = static_cast<long>(i);
  }
  std::vector<uint32_t> idx;
  for (long o : outer) {
    if (o < 0) continue;
    const size_t i = static_cast<size_t>(o);
    const double along = horiz ? P.x[i] - P.x0 : P.y[i] - P.y0;  // from the edge's low end
    if (along >= a - tol && along <= b + tol) idx.push_back(static_cast<uint32_t>(i));
  }
  std::sort(idx.begin(), idx.end());
  return idx;
}

double edge_length(const ExperimentConfig& cfg, const std::string& edge) {
  return edge == "top" || edge == "bottom" ? cfg.geometry.length : cfg.geometry.width;
}

std::vector<uint32_t> region_points(const Load::SetupContext& c) {
  const Regions regions(c.cfg);
  return points_in(c.points, regions.get(c.spec.region));
}

std::vector<uint32_t> points_in(const Points& P, const Shape& region) {
  std::vector<uint32_t> idx;
  for (size_t i = 0; i < P.n; ++i)
    if (region.contains(P.x[i], P.y[i])) idx.push_back(static_cast<uint32_t>(i));
  return idx;
}

std::vector<uint32_t> region_boundary(const Load::SetupContext& c, double& scale) {
  const Regions regions(c.cfg);
  const PointSet* set = regions.set(c.spec.region);
  if (set && set->dim != 1)
    throw InputError(c.cfg.file, c.spec.line_of("region"), c.key + ".region",
                     fmt::format("expected a physical curve of {} (a traction acts on a boundary), got the surface \"{}\"",
                                 c.cfg.geometry.file, c.spec.region));
  const Shape& region = regions.get(c.spec.region);
  // A curve of a mesh: the points of the elements along it, and its own length. A [[region]] on a
  // point set: its boundary points there, each standing for its spacing of boundary (an estimate).
  std::vector<uint32_t> idx = set ? set->points : boundary_points_in(c.points, region);
  if (idx.empty())
    no_points_selected(c, "region", fmt::format("no boundary point of the body lies in region \"{}\"", c.spec.region));
  double vol = 0, spacings = 0;
  for (uint32_t i : idx) vol += c.points.vol[i], spacings += c.points.spacing(i);
  const double length = set ? set->length : c.points.on_lattice ? boundary_length_in(c.cfg, region, c.points.dx) : spacings;
  scale = length * c.points.thickness / vol;
  return idx;
}

void no_points_selected(const Load::SetupContext& ctx, const std::string& key, const std::string& detail) {
  throw InputError(ctx.cfg.file, ctx.spec.line_of(key), ctx.key + "." + key,
                   fmt::format("the load selects no points: {} (spacing {} m)", detail, ctx.points.dx));
}

ParamSpec box_param_spec() {
  return {.name = "box", .kind = ParamSpec::Kind::Pairs, .unit = "m",
          .doc = "[[x0, y0], [x1, y1]]: the points whose cell centre lies in it", .size = 2};
}

ParamSpec vector_param_spec(const std::string& name, const std::string& unit, const std::string& doc) {
  return {.name = name, .kind = ParamSpec::Kind::Reals, .unit = unit, .doc = doc, .size = 2};
}

void check_box_load(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  check_box(p, "box", c, s);
  check_history(p, s);
}

ParamSpec components_param_spec(const std::string& doc) {
  return {.name = "components", .kind = ParamSpec::Kind::Strings, .default_value = "[\"x\", \"y\"]", .doc = doc,
          .choices = {"x", "y"}};
}

void check_box_components(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  check_box(p, "box", c, s);
  if (p.string_list("components").empty()) s.fail("components", "expected [\"x\"], [\"y\"] or [\"x\", \"y\"]");
}

uint8_t components_mask(const ParamValues& p) {
  uint8_t mask = 0;
  for (const auto& c : p.string_list("components")) mask |= c == "x" ? 1 : 2;
  return mask;
}

BoxLoad::BoxLoad(const ParamValues& p) : box_(box_of(p, "box")) {}

std::vector<uint32_t> BoxLoad::select(const SetupContext& c) {
  if (!c.spec.region.empty()) {
    std::vector<uint32_t> idx = region_points(c);
    if (idx.empty()) no_points_selected(c, "region", fmt::format("no point lies in region \"{}\"", c.spec.region));
    return idx;
  }
  std::vector<uint32_t> idx = points_in_box(c.points, box_);
  if (idx.empty()) no_points_selected(c, "box", "no cell centre lies in the box");
  return idx;
}

}  // namespace pdlab
