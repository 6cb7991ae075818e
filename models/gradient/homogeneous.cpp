// Homogeneous material: every point has the [material] values.
#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class Homogeneous final : public GradientLaw {
public:
  double value(double at_from, double, double) const override { return at_from; }
};
}  // namespace

void register_homogeneous_gradient() {
  Registry<GradientLaw>::instance().add({"homogeneous", "no gradient: E, rho, G0 (or K_IC) from [material]", "", {},
                                         [](const ParamValues&) { return std::make_unique<Homogeneous>(); }});
}
}  // namespace pdlab
