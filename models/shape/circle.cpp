// The circle shape: `center = [x, y]`, `radius` [m].
#include <algorithm>
#include <cmath>
#include <numbers>

#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {

// Segments no longer than h around a circle (shared with the annulus).
void circle_boundary(double cx, double cy, double r, double h, std::vector<Segment>& out) {
  const long n = std::max(8L, static_cast<long>(std::ceil(2 * std::numbers::pi * r / h)));
  for (long k = 0; k < n; ++k) {
    const double t0 = 2 * std::numbers::pi * static_cast<double>(k) / n, t1 = 2 * std::numbers::pi * static_cast<double>(k + 1) / n;
    out.push_back({cx + r * std::cos(t0), cy + r * std::sin(t0), cx + r * std::cos(t1), cy + r * std::sin(t1)});
  }
}

namespace {

class Circle final : public Shape {
public:
  explicit Circle(const ParamValues& p) : cx_(p.reals("center")[0]), cy_(p.reals("center")[1]), r_(p.real("radius")) {}
  bool contains(double x, double y) const override { return (x - cx_) * (x - cx_) + (y - cy_) * (y - cy_) <= r_ * r_; }
  Box bounds() const override { return {cx_ - r_, cy_ - r_, cx_ + r_, cy_ + r_}; }
  double area() const override { return std::numbers::pi * r_ * r_; }
  void boundary(double h, std::vector<Segment>& out) const override { circle_boundary(cx_, cy_, r_, h, out); }

private:
  double cx_, cy_, r_;
};

void check(const ParamValues& p, const ExperimentConfig&, Section& s) {
  const auto& c = p.reals("center");
  if (!std::isfinite(c[0]) || !std::isfinite(c[1])) s.fail("center", "expected a finite [x, y] in m");
  if (!std::isfinite(p.real("radius"))) s.fail("radius", "expected a finite positive radius in m");
}

}  // namespace

void register_circle_shape() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "center", .kind = K::Reals, .unit = "m", .doc = "[x, y]: the centre", .size = 2},
      {.name = "radius", .kind = K::Real, .unit = "m", .doc = "the radius", .min = 0.0, .min_exclusive = true},
  };
  Registry<Shape>::instance().add({"circle", "a disk of a radius about a centre", "", std::move(params),
                                   [](const ParamValues& p) { return std::make_unique<Circle>(p); }, check});
}

}  // namespace pdlab
