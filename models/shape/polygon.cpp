// The polygon shape: `vertices = [[x, y], ...]` [m], at least three, either orientation, simple
// (no two edges cross); inside by the even-odd crossing rule.
#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

double cross(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

// Edges (a, b) and (c, d) share a point (touching included).
bool edges_meet(const std::array<double, 2>& a, const std::array<double, 2>& b, const std::array<double, 2>& c,
                const std::array<double, 2>& d) {
  const double d1 = cross(c[0], c[1], d[0], d[1], a[0], a[1]), d2 = cross(c[0], c[1], d[0], d[1], b[0], b[1]);
  const double d3 = cross(a[0], a[1], b[0], b[1], c[0], c[1]), d4 = cross(a[0], a[1], b[0], b[1], d[0], d[1]);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  const auto on = [](const std::array<double, 2>& p, const std::array<double, 2>& q, const std::array<double, 2>& r, double o) {
    return o == 0 && std::min(p[0], q[0]) <= r[0] && r[0] <= std::max(p[0], q[0]) && std::min(p[1], q[1]) <= r[1] &&
           r[1] <= std::max(p[1], q[1]);
  };
  return on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4);
}

class Polygon final : public Shape {
public:
  explicit Polygon(const ParamValues& p) : v_(p.pairs("vertices")) {
    b_ = {v_[0][0], v_[0][1], v_[0][0], v_[0][1]};
    for (const auto& q : v_)
      b_.x0 = std::min(b_.x0, q[0]), b_.y0 = std::min(b_.y0, q[1]), b_.x1 = std::max(b_.x1, q[0]), b_.y1 = std::max(b_.y1, q[1]);
  }
  bool contains(double x, double y) const override {
    if (!b_.contains(x, y)) return false;
    bool in = false;
    for (size_t i = 0, j = v_.size() - 1; i < v_.size(); j = i++) {
      const auto &a = v_[i], &b = v_[j];
      if ((a[1] > y) != (b[1] > y) && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0]) in = !in;
    }
    return in;
  }
  Box bounds() const override { return b_; }
  double area() const override {
    double s = 0;
    for (size_t i = 0, j = v_.size() - 1; i < v_.size(); j = i++) s += v_[j][0] * v_[i][1] - v_[i][0] * v_[j][1];
    return 0.5 * std::abs(s);
  }
  void boundary(double h, std::vector<Segment>& out) const override {
    for (size_t i = 0; i < v_.size(); ++i) {
      const auto &a = v_[i], &b = v_[(i + 1) % v_.size()];
      const long n = std::max(1L, static_cast<long>(std::ceil(std::hypot(b[0] - a[0], b[1] - a[1]) / h)));
      for (long k = 0; k < n; ++k) {
        const double s0 = static_cast<double>(k) / n, s1 = static_cast<double>(k + 1) / n;
        out.push_back({a[0] + s0 * (b[0] - a[0]), a[1] + s0 * (b[1] - a[1]), a[0] + s1 * (b[0] - a[0]), a[1] + s1 * (b[1] - a[1])});
      }
    }
  }

private:
  std::vector<std::array<double, 2>> v_;
  Box b_;
};

void check(const ParamValues& p, const ExperimentConfig&, Section& s) {
  const auto& v = p.pairs("vertices");
  if (v.size() < 3) s.fail("vertices", fmt::format("expected at least three [x, y] vertices in m, got {}", v.size()));
  if (v.size() > kMaxPolygonVertices)
    s.fail("vertices", fmt::format("expected at most {} vertices, got {}", kMaxPolygonVertices, v.size()));
  for (const auto& q : v)
    if (!std::isfinite(q[0]) || !std::isfinite(q[1])) s.fail("vertices", "expected finite coordinates in m");
  const size_t n = v.size();
  for (size_t i = 0; i < n; ++i) {
    if (v[i] == v[(i + 1) % n]) s.fail("vertices", fmt::format("vertex {} repeats the one before it", (i + 1) % n));
    for (size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // neighbouring edges share their vertex
      if (edges_meet(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]))
        s.fail("vertices", fmt::format("expected a simple polygon: edge {} ({}, {})-({}, {}) meets edge {} ({}, {})-({}, {})", i,
                                       v[i][0], v[i][1], v[(i + 1) % n][0], v[(i + 1) % n][1], j, v[j][0], v[j][1],
                                       v[(j + 1) % n][0], v[(j + 1) % n][1]));
    }
  }
  double a = 0;
  for (size_t i = 0, j = n - 1; i < n; j = i++) a += v[j][0] * v[i][1] - v[i][0] * v[j][1];
  if (!(std::abs(a) > 0)) s.fail("vertices", "expected a polygon of non-zero area");
}

}  // namespace

void register_polygon_shape() {
  std::vector<ParamSpec> params = {
      {.name = "vertices", .kind = ParamSpec::Kind::Pairs, .unit = "m",
       .doc = "[[x, y], ...]: at least three corners, either orientation, no two edges crossing"},
  };
  Registry<Shape>::instance().add({"polygon", "a simple polygon given by its vertices", "", std::move(params),
                                   [](const ParamValues& p) { return std::make_unique<Polygon>(p); }, check});
}

}  // namespace pdlab
