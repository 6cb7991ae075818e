// Linear gradient, P(t) = P0 + (P1 - P0) t (paper Sec. 5.2, Table 1, after Rousseau & Tippur 2001).
#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class Linear final : public GradientLaw {
public:
  double value(double p0, double p1, double t) const override { return p0 + (p1 - p0) * t; }
};
}  // namespace

void register_linear_gradient() {
  Registry<GradientLaw>::instance().add({"linear", "P = P0 + (P1 - P0) t along the axis",
                                         "paper Sec. 5.2; Rousseau & Tippur 2001", {},
                                         [](const ParamValues&) { return std::make_unique<Linear>(); }});
}
}  // namespace pdlab
