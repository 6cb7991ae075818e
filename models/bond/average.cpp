// Average bond (Cheng et al. 2015, paper eq. 11): E_b = (E_A + E_B)/2, G0_b = (G_A + G_B)/2.
#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class Average final : public BondRule {
public:
  BondProps combine(const MaterialProps& a, const MaterialProps& b, const MaterialProps&) const override {
    return {0.5 * (a.E + b.E), 0.5 * (a.G0 + b.G0)};
  }
};
}  // namespace

void register_average_bond() {
  Registry<BondRule>::instance().add({"average", "arithmetic mean of E and G0 of the two ends",
                                      "Cheng et al. 2015; paper eq. 11", {},
                                      [](const ParamValues&) { return std::make_unique<Average>(); }});
}
}  // namespace pdlab
