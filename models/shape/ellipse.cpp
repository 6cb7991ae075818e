// The ellipse shape: `center = [x, y]`, `semi_axes = [a, b]` [m] along its own axes, turned by
// `rotation` [rad] counter-clockwise from x.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "pdlab/shapes.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

class Ellipse final : public Shape {
public:
  explicit Ellipse(const ParamValues& p)
      : cx_(p.reals("center")[0]), cy_(p.reals("center")[1]), a_(p.reals("semi_axes")[0]), b_(p.reals("semi_axes")[1]),
        c_(std::cos(p.real("rotation"))), s_(std::sin(p.real("rotation"))) {}
  bool contains(double x, double y) const override {
    const double dx = x - cx_, dy = y - cy_;
    const double u = (c_ * dx + s_ * dy) / a_, v = (-s_ * dx + c_ * dy) / b_;
    return u * u + v * v <= 1.0;
  }
  Box bounds() const override {
    const double hx = std::sqrt(a_ * a_ * c_ * c_ + b_ * b_ * s_ * s_), hy = std::sqrt(a_ * a_ * s_ * s_ + b_ * b_ * c_ * c_);
    return {cx_ - hx, cy_ - hy, cx_ + hx, cy_ + hy};
  }
  double area() const override { return std::numbers::pi * a_ * b_; }
  void boundary(double h, std::vector<Segment>& out) const override {
    // Ramanujan's perimeter bounds the number of segments needed.
    const double per = std::numbers::pi * (3 * (a_ + b_) - std::sqrt((3 * a_ + b_) * (a_ + 3 * b_)));
    const long n = std::max(8L, static_cast<long>(std::ceil(per / h)) * 2);
    const auto at = [&](long k, double& x, double& y) {
      const double t = 2 * std::numbers::pi * static_cast<double>(k) / n;
      const double u = a_ * std::cos(t), v = b_ * std::sin(t);
      x = cx_ + c_ * u - s_ * v, y = cy_ + s_ * u + c_ * v;
    };
    for (long k = 0; k < n; ++k) {
      Segment g;
      at(k, g.ax, g.ay);
      at(k + 1, g.bx, g.by);
      out.push_back(g);
    }
  }

private:
  double cx_, cy_, a_, b_, c_, s_;
};

void check(const ParamValues& p, const ExperimentConfig&, Section& s) {
  const auto& c = p.reals("center");
  if (!std::isfinite(c[0]) || !std::isfinite(c[1])) s.fail("center", "expected a finite [x, y] in m");
  const auto& ab = p.reals("semi_axes");
  for (double v : ab)
    if (!(v > 0) || !std::isfinite(v)) s.fail("semi_axes", "expected [a, b], two positive lengths in m");
  if (!std::isfinite(p.real("rotation"))) s.fail("rotation", "expected a finite angle in rad");
}

}  // namespace

void register_ellipse_shape() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "center", .kind = K::Reals, .unit = "m", .doc = "[x, y]: the centre", .size = 2},
      {.name = "semi_axes", .kind = K::Reals, .unit = "m",
       .doc = "[a, b]: the semi-axes along the ellipse's own x and y", .size = 2},
      {.name = "rotation", .kind = K::Real, .default_value = "0", .unit = "rad",
       .doc = "the angle of the ellipse's own x axis from x, counter-clockwise"},
  };
  Registry<Shape>::instance().add({"ellipse", "an ellipse of two semi-axes about a centre, rotated", "", std::move(params),
                                   [](const ParamValues& p) { return std::make_unique<Ellipse>(p); }, check});
}

}  // namespace pdlab
