// The annulus shape: `center = [x, y]`, `inner_radius` < `outer_radius` [m]: a ring.
#include <cmath>
#include <numbers>

#include <fmt/core.h>

#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {

void circle_boundary(double cx, double cy, double r, double h, std::vector<Segment>& out);  // circle.cpp

namespace {

class Annulus final : public Shape {
public:
  explicit Annulus(const ParamValues& p)
      : cx_(p.reals("center")[0]), cy_(p.reals("center")[1]), ri_(p.real("inner_radius")), ro_(p.real("outer_radius")) {}
  bool contains(double x, double y) const override {
    const double r2 = (x - cx_) * (x - cx_) + (y - cy_) * (y - cy_);
    return r2 <= ro_ * ro_ && r2 >= ri_ * ri_;
  }
  Box bounds() const override { return {cx_ - ro_, cy_ - ro_, cx_ + ro_, cy_ + ro_}; }
  double area() const override { return std::numbers::pi * (ro_ * ro_ - ri_ * ri_); }
  void boundary(double h, std::vector<Segment>& out) const override {
    circle_boundary(cx_, cy_, ro_, h, out);
    circle_boundary(cx_, cy_, ri_, h, out);
  }

private:
  double cx_, cy_, ri_, ro_;
};

void check(const ParamValues& p, const ExperimentConfig&, Section& s) {
  const auto& c = p.reals("center");
  if (!std::isfinite(c[0]) || !std::isfinite(c[1])) s.fail("center", "expected a finite [x, y] in m");
  if (!std::isfinite(p.real("outer_radius"))) s.fail("outer_radius", "expected a finite radius in m");
  if (!(p.real("inner_radius") < p.real("outer_radius")))
    s.fail("inner_radius", fmt::format("expected inner_radius < outer_radius = {} m, got {}", p.real("outer_radius"),
                                       p.real("inner_radius")));
}

}  // namespace

void register_annulus_shape() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "center", .kind = K::Reals, .unit = "m", .doc = "[x, y]: the centre", .size = 2},
      {.name = "inner_radius", .kind = K::Real, .unit = "m", .doc = "the hole's radius", .min = 0.0,
       .min_exclusive = true},
      {.name = "outer_radius", .kind = K::Real, .unit = "m", .doc = "the outer radius", .min = 0.0,
       .min_exclusive = true},
  };
  Registry<Shape>::instance().add({"annulus", "a ring between two radii about a centre", "", std::move(params),
                                   [](const ParamValues& p) { return std::make_unique<Annulus>(p); }, check});
}

}  // namespace pdlab
