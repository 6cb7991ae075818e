// The body, its lattice and the named regions (shapes.hpp).
#include "pdlab/shapes.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include <fmt/core.h>

#include "pdlab/bucket_grid.hpp"
#include "pdlab/cloud_geometry.hpp"
#include "pdlab/error.hpp"
#include "pdlab/point_source.hpp"

namespace pdlab {

std::unique_ptr<Shape> make_shape(const ShapeSpec& spec, const std::string& file) {
  register_builtin_plugins();
  const auto* info = Registry<Shape>::instance().find(spec.kind);
  if (!info) throw InputError(file, spec.line, "shape", fmt::format("unknown shape plugin \"{}\"", spec.kind));
  try {
    return info->make(spec.params);
  } catch (const InputError& e) {
    if (!e.file().empty()) throw;
    throw InputError(file, e.line() ? e.line() : spec.line, e.key(), e.message());
  }
}

Body::Body(const ExperimentConfig& cfg) {
  plain_ = cfg.geometry.plain();
  ops_.push_back({make_shape(cfg.geometry.body, cfg.file), true});
  for (const auto& [add, spec] : cfg.geometry.ops) ops_.push_back({make_shape(spec, cfg.file), add});
  bounds_ = ops_[0].shape->bounds();
  for (const auto& op : ops_)
    if (op.add) {
      const Box b = op.shape->bounds();
      bounds_ = {std::min(bounds_.x0, b.x0), std::min(bounds_.y0, b.y0), std::max(bounds_.x1, b.x1), std::max(bounds_.y1, b.y1)};
    }
}

bool Body::contains(double x, double y) const {
  bool in = false;
  for (const auto& op : ops_)
    if (op.add ? !in : in) in = op.shape->contains(x, y) ? op.add : in;
  return in;
}

std::vector<Segment> Body::boundary(double h) const {
  std::vector<Segment> all, out;
  for (const auto& op : ops_) op.shape->boundary(h, all);
  const double eps = 0.25 * h;  // well beyond a chord's sagitta, h^2 / (8 r) for a circle of radius r >= h
  for (const Segment& g : all) {
    const double mx = 0.5 * (g.ax + g.bx), my = 0.5 * (g.ay + g.by);
    const double len = std::hypot(g.bx - g.ax, g.by - g.ay);
    if (!(len > 0)) continue;
    const double nx = -(g.by - g.ay) / len * eps, ny = (g.bx - g.ax) / len * eps;
    if (contains(mx + nx, my + ny) != contains(mx - nx, my - ny)) out.push_back(g);
  }
  return out;
}

namespace {

// The fraction of each lattice cell inside the body: 1 or 0 by its centre, and with `cut` the
// cells near the boundary sub-sampled on a 32 x 32 grid of their own.
std::vector<double> cell_fractions(const Body& body, const Points& P, bool cut) {
  const size_t nx = static_cast<size_t>(P.nx), ny = static_cast<size_t>(P.ny);
  std::vector<double> f(nx * ny, 0.0);
  for (size_t j = 0; j < ny; ++j)
    for (size_t i = 0; i < nx; ++i)
      f[j * nx + i] = body.contains(P.x0 + (static_cast<double>(i) + 0.5) * P.dx, P.y0 + (static_cast<double>(j) + 0.5) * P.dx);
  if (!cut) return f;
  std::vector<uint8_t> near(nx * ny, 0);
  const auto mark = [&](double x, double y) {
    const long ci = static_cast<long>(std::floor((x - P.x0) / P.dx)), cj = static_cast<long>(std::floor((y - P.y0) / P.dx));
    for (long b = cj - 1; b <= cj + 1; ++b)
      for (long a = ci - 1; a <= ci + 1; ++a)
        if (a >= 0 && b >= 0 && a < P.nx && b < P.ny) near[static_cast<size_t>(b) * nx + static_cast<size_t>(a)] = 1;
  };
  for (const Segment& g : body.boundary(P.dx / 8)) mark(g.ax, g.ay), mark(g.bx, g.by);
  constexpr int k = 32;
  for (size_t c = 0; c < nx * ny; ++c) {
    if (!near[c]) continue;
    const double cx = P.x0 + static_cast<double>(c % nx) * P.dx, cy = P.y0 + static_cast<double>(c / nx) * P.dx;
    int in = 0;
    for (int b = 0; b < k; ++b)
      for (int a = 0; a < k; ++a) in += body.contains(cx + (a + 0.5) * P.dx / k, cy + (b + 0.5) * P.dx / k);
    f[c] = static_cast<double>(in) / (k * k);
  }
  return f;
}

}  // namespace

void build_lattice(const ExperimentConfig& cfg, Points& P) {
  const auto& g = cfg.geometry;
  const double dx = cfg.discretization.dx;
  P.dx = dx;
  P.thickness = g.thickness;
  if (g.plain() && !cfg.discretization.cut_volume) {  // the full grid, as it always was
    P.nx = std::max(1, static_cast<int>(std::lround(g.length / dx)));
    P.ny = std::max(1, static_cast<int>(std::lround(g.width / dx)));
    P.n = static_cast<size_t>(P.nx) * P.ny;
    P.x.resize(P.n), P.y.resize(P.n), P.vol.assign(P.n, dx * dx * g.thickness);
    for (int j = 0; j < P.ny; ++j)
      for (int i = 0; i < P.nx; ++i) {
        const size_t k = P.index(i, j);
        P.x[k] = (i + 0.5) * dx;
        P.y[k] = (j + 0.5) * dx;
      }
    return;
  }
  const Body body(cfg);
  const Box b = body.bounds();
  const bool cut = cfg.discretization.cut_volume;
  const auto cells = [&](double extent) {
    return std::max(1, static_cast<int>(cut ? std::ceil(extent / dx - 1e-9) : std::lround(extent / dx)));
  };
  P.x0 = b.x0, P.y0 = b.y0;
  P.nx = cells(b.x1 - b.x0), P.ny = cells(b.y1 - b.y0);
  const std::vector<double> f = cell_fractions(body, P, cut);
  P.lattice.assign(f.size(), -1);
  P.x.clear(), P.y.clear(), P.vol.clear(), P.cell.clear();
  for (size_t c = 0; c < f.size(); ++c) {
    if (!(f[c] > 0)) continue;
    P.lattice[c] = static_cast<int32_t>(P.x.size());
    P.cell.push_back(static_cast<uint32_t>(c));
    P.x.push_back(P.x0 + (static_cast<double>(c % static_cast<size_t>(P.nx)) + 0.5) * dx);
    P.y.push_back(P.y0 + (static_cast<double>(c / static_cast<size_t>(P.nx)) + 0.5) * dx);
    P.vol.push_back(f[c] * dx * dx * g.thickness);
  }
  P.n = P.x.size();
  if (P.n == 0)
    throw InputError(cfg.file, g.ops.empty() ? g.body.line : g.ops.back().second.line, "geometry",
                     fmt::format("the body holds no lattice point at dx = {} m (a subtraction removes everything, or "
                                 "the shape is smaller than a cell)", dx));
  if (P.n == f.size()) P.lattice.clear(), P.cell.clear();  // every cell: the full grid
}

size_t count_pieces(const Points& P) {
  std::optional<NearPoints> near;
  if (!P.on_lattice) near = near_points(P);
  std::vector<uint8_t> seen(P.n, 0);
  std::vector<size_t> stack;
  size_t pieces = 0;
  for (size_t s = 0; s < P.n; ++s) {
    if (seen[s]) continue;
    ++pieces;
    seen[s] = 1, stack.assign(1, s);
    while (!stack.empty()) {
      const size_t k = stack.back();
      stack.pop_back();
      if (near) {
        near->each(k, [&](size_t q) {
          if (!seen[q]) seen[q] = 1, stack.push_back(q);
        });
        continue;
      }
      const int i = P.col(k), j = P.row(k);
      for (int b = j - 1; b <= j + 1; ++b)
        for (int a = i - 1; a <= i + 1; ++a) {
          const long q = P.at(a, b);
          if (q >= 0 && !seen[static_cast<size_t>(q)]) seen[static_cast<size_t>(q)] = 1, stack.push_back(static_cast<size_t>(q));
        }
    }
  }
  return pieces;
}

double body_area(const Points& P) {
  double v = 0;
  for (size_t i = 0; i < P.n; ++i) v += P.vol[i];
  return v / P.thickness;
}

PointSpacing point_spacing(const Points& P) {
  if (P.n == 0) return {};
  PointSpacing s{std::sqrt(body_area(P) / static_cast<double>(P.n)), P.spacing(0), P.spacing(0)};
  for (size_t k = 1; k < P.n; ++k) s.min = std::min(s.min, P.spacing(k)), s.max = std::max(s.max, P.spacing(k));
  return s;
}

namespace {

// A named set of a mesh or point file as a region: the part of the plane nearer to one of its
// points than to any other point of the body (the union of its points' Voronoi cells), so that a
// point of the body lies in it exactly when it is one of the set's points. `grid` is a bucket grid
// over the whole cloud, which every set of it may share.
class PointSetShape : public Shape {
public:
  PointSetShape(std::shared_ptr<const PointCloud> cloud, std::shared_ptr<const detail::BucketGrid> grid, const PointSet& s)
      : cloud_(std::move(cloud)), c_(*cloud_), grid_(std::move(grid)), in_(c_.size(), 0), area_(0) {
    const PointCloud& c = c_;
    bounds_ = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (uint32_t k : s.points) {
      in_[k] = 1, area_ += c.area[k];
      const double h = 0.5 * std::sqrt(c.area[k]);
      bounds_ = {std::min(bounds_.x0, c.x[k] - h), std::min(bounds_.y0, c.y[k] - h), std::max(bounds_.x1, c.x[k] + h),
                 std::max(bounds_.y1, c.y[k] + h)};
    }
  }
  bool contains(double x, double y) const override { return in_[nearest(x, y)] != 0; }
  Box bounds() const override { return bounds_; }
  double area() const override { return area_; }  // the set's points' areas [m^2]
  void boundary(double, std::vector<Segment>&) const override {}  // none drawn: the set's curve length stands for it

private:
  size_t nearest(double x, double y) const {
    double d2 = 0;
    return grid_->nearest(c_.x, c_.y, x, y, SIZE_MAX, d2);
  }
  std::shared_ptr<const PointCloud> cloud_;
  const PointCloud& c_;
  std::shared_ptr<const detail::BucketGrid> grid_;
  std::vector<uint8_t> in_;
  double area_;
  Box bounds_;
};

std::shared_ptr<const detail::BucketGrid> grid_of(const PointCloud& c) {
  return std::make_shared<const detail::BucketGrid>(c.x, c.y, 0.0);
}

}  // namespace

Regions::Regions(const ExperimentConfig& cfg) {
  for (const auto& r : cfg.regions) shapes_.emplace_back(r.name, make_shape(r.shape, cfg.file));
  if (const auto& c = cfg.geometry.cloud) {
    cloud_ = c;
    const auto grid = grid_of(*c);  // one for all the sets
    for (const PointSet& s : c->sets) {
      shapes_.emplace_back(s.name, std::make_unique<PointSetShape>(c, grid, s));
      sets_.emplace_back(s.name, &s);
    }
  }
}

std::unique_ptr<Shape> region_shape(const ExperimentConfig& cfg, const std::string& name) {
  for (const auto& r : cfg.regions)
    if (r.name == name) return make_shape(r.shape, cfg.file);
  if (const auto& c = cfg.geometry.cloud)
    if (const PointSet* s = c->set(name)) return std::make_unique<PointSetShape>(c, grid_of(*c), *s);
  throw std::out_of_range("no region named " + name);
}

const PointSet* Regions::set(const std::string& name) const {
  for (const auto& [n, s] : sets_)
    if (n == name) return s;
  return nullptr;
}

const Shape& Regions::get(const std::string& name) const {
  for (const auto& [n, s] : shapes_)
    if (n == name) return *s;
  throw std::out_of_range("no region named " + name);
}

std::vector<uint32_t> boundary_points_in(const Points& P, const Shape& region) {
  std::vector<uint32_t> idx;
  if (!P.on_lattice) {
    const std::vector<uint8_t> edge = boundary_flags(P, near_points(P));
    for (size_t k = 0; k < P.n; ++k)
      if (edge[k] && region.contains(P.x[k], P.y[k])) idx.push_back(static_cast<uint32_t>(k));
    return idx;
  }
  for (size_t k = 0; k < P.n; ++k) {
    if (!region.contains(P.x[k], P.y[k])) continue;
    const int i = P.col(k), j = P.row(k);
    if (P.at(i - 1, j) < 0 || P.at(i + 1, j) < 0 || P.at(i, j - 1) < 0 || P.at(i, j + 1) < 0)
      idx.push_back(static_cast<uint32_t>(k));
  }
  return idx;
}

// A segment crossing the region's edge counts with its part inside, the crossing found by bisection.
double boundary_length_in(const ExperimentConfig& cfg, const Shape& region, double dx) {
  double len = 0;
  for (const Segment& g : Body(cfg).boundary(dx / 8)) {
    const bool a = region.contains(g.ax, g.ay), b = region.contains(g.bx, g.by);
    const double l = std::hypot(g.bx - g.ax, g.by - g.ay);
    if (a && b) len += l;
    if (a == b) continue;
    double lo = 0, hi = 1;  // the crossing lies between lo and hi, from the end inside
    for (int it = 0; it < 40; ++it) {
      const double m = 0.5 * (lo + hi);
      const double s = a ? m : 1 - m;
      (region.contains(g.ax + s * (g.bx - g.ax), g.ay + s * (g.by - g.ay)) ? lo : hi) = m;
    }
    len += lo * l;
  }
  return len;
}

}  // namespace pdlab
