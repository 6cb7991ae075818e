// Exponential gradient, P(t) = P0 exp(ln(P1/P0) t) (paper Sec. 6.3, eqs. 22-24).
#include <cmath>

#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class Exponential final : public GradientLaw {
public:
  double value(double p0, double p1, double t) const override { return p0 * std::exp(std::log(p1 / p0) * t); }
};
}  // namespace

void register_exponential_gradient() {
  Registry<GradientLaw>::instance().add({"exponential", "P = P0 exp(ln(P1/P0) t) along the axis",
                                         "paper Sec. 6.3, eqs. 22-24", {},
                                         [](const ParamValues&) { return std::make_unique<Exponential>(); }});
}
}  // namespace pdlab
