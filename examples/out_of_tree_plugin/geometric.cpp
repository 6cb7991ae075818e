// An out-of-tree bond rule, built as its own shared library against an installed pdlab:
// the geometric mean of the two ends, E_b = sqrt(E_A E_B), G0_b = sqrt(G_A G_B).
// By the AM-GM inequality it never exceeds the arithmetic mean of the built-in "average" rule
// (Cheng et al. 2015, paper eq. 11), with equality only where E_A = E_B: across a gradient every
// bond is softer than an "average" bond.
#include <cmath>
#include <memory>

#include <pdlab/plugin_api.hpp>
#include <pdlab/plugins.hpp>

namespace {

class Geometric final : public pdlab::BondRule {
public:
  pdlab::BondProps combine(const pdlab::MaterialProps& a, const pdlab::MaterialProps& b,
                           const pdlab::MaterialProps&) const override {
    return {std::sqrt(a.E * b.E), std::sqrt(a.G0 * b.G0)};
  }
};

// The registration function: the same call a built-in plugin makes (models/bond/average.cpp).
void register_geometric_bond() {
  pdlab::Registry<pdlab::BondRule>::instance().add(
      {"geometric", "geometric mean of E and G0 of the two ends (out-of-tree example)",
       "examples/out_of_tree_plugin; compare Cheng et al. 2015, paper eq. 11", {},
       [](const pdlab::ParamValues&) { return std::make_unique<Geometric>(); }});
}

}  // namespace

// Exports pdlab_plugin_abi() and pdlab_plugin_register(), which the loader looks up.
PDLAB_PLUGIN_ENTRY(register_geometric_bond)
