// The rectangle shape: in [geometry], `length` x `width` from the origin (the plate every scene
// had before shapes, the same points bit for bit); in any other shape table,
// `box = [[x0, y0], [x1, y1]]`.
#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

class Rectangle final : public Shape {
public:
  explicit Rectangle(const ParamValues& p) {
    if (p.has("box") && !p.pairs("box").empty()) {
      const auto& b = p.pairs("box");
      b_ = {b[0][0], b[0][1], b[1][0], b[1][1]};
    } else {
      b_ = {0, 0, p.real("length"), p.real("width")};
    }
  }
  bool contains(double x, double y) const override { return b_.contains(x, y); }
  Box bounds() const override { return b_; }
  double area() const override { return (b_.x1 - b_.x0) * (b_.y1 - b_.y0); }
  void boundary(double h, std::vector<Segment>& out) const override {
    const double c[5][2] = {{b_.x0, b_.y0}, {b_.x1, b_.y0}, {b_.x1, b_.y1}, {b_.x0, b_.y1}, {b_.x0, b_.y0}};
    for (int e = 0; e < 4; ++e) {
      const double len = std::hypot(c[e + 1][0] - c[e][0], c[e + 1][1] - c[e][1]);
      const long n = std::max(1L, static_cast<long>(std::ceil(len / h)));
      for (long k = 0; k < n; ++k) {
        const double s0 = static_cast<double>(k) / n, s1 = static_cast<double>(k + 1) / n;
        out.push_back({c[e][0] + s0 * (c[e + 1][0] - c[e][0]), c[e][1] + s0 * (c[e + 1][1] - c[e][1]),
                       c[e][0] + s1 * (c[e + 1][0] - c[e][0]), c[e][1] + s1 * (c[e + 1][1] - c[e][1])});
      }
    }
  }

private:
  Box b_;
};

void check(const ParamValues& p, const ExperimentConfig&, Section& s) {
  const bool in_geometry = s.path() == "geometry";
  if (s.has("box")) {
    if (s.has("length") || s.has("width")) s.fail(s.has("length") ? "length" : "width", "conflicts with box: give box or length and width");
    const auto& b = p.pairs("box");
    if (b.size() != 2) s.fail("box", "expected [[x0, y0], [x1, y1]] in m");
    if (!(b[1][0] > b[0][0] && b[1][1] > b[0][1]) || !std::isfinite(b[0][0] + b[0][1] + b[1][0] + b[1][1]))
      s.fail("box", "expected finite corners with x0 < x1 and y0 < y1");
    return;
  }
  if (!in_geometry) s.fail("box", "missing: a rectangle here is box = [[x0, y0], [x1, y1]] in m");
  for (const char* k : {"length", "width"}) {
    if (!s.has(k)) s.fail(k, "missing required key (a positive length in m)");
    if (!(p.real(k) > 0) || !std::isfinite(p.real(k))) s.fail(k, fmt::format("expected a positive length in m, got {}", p.real(k)));
  }
}

}  // namespace

void register_rectangle_shape() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "length", .kind = K::Real, .default_value = "0", .unit = "m",
       .doc = "along x from the origin ([geometry], with width)"},
      {.name = "width", .kind = K::Real, .default_value = "0", .unit = "m",
       .doc = "along y from the origin ([geometry], with length)"},
      {.name = "box", .kind = K::Pairs, .default_value = "[]", .unit = "m",
       .doc = "[[x0, y0], [x1, y1]]: the rectangle anywhere (instead of length and width)"},
  };
  Registry<Shape>::instance().add({"rectangle", "an axis-aligned rectangle: length x width from the origin, or a box",
                                   "", std::move(params), [](const ParamValues& p) { return std::make_unique<Rectangle>(p); },
                                   check});
}

}  // namespace pdlab
