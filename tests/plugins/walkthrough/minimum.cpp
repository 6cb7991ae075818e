// Minimum bond rule: E_b = min(E_A, E_B), G0_b = min(G_A, G_B): the weaker end governs the bond.
// It is a lower bound of every mean of the two ends (average, harmonic, geometric).
// The docs/plugins.md walkthrough for a bond rule.
#include <algorithm>

#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class Minimum final : public BondRule {
public:
  BondProps combine(const MaterialProps& a, const MaterialProps& b, const MaterialProps&) const override {
    return {std::min(a.E, b.E), std::min(a.G0, b.G0)};
  }
};
}  // namespace

void register_minimum_bond() {
  Registry<BondRule>::instance().add({"minimum", "the smaller E and G0 of the two ends (the weaker end governs)",
                                      "a lower bound of the mean rules of paper Sec. 3", {},
                                      [](const ParamValues&) { return std::make_unique<Minimum>(); }});
}
}  // namespace pdlab
