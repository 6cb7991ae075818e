// Per-point material from a gradient law (material.hpp).
#include "pdlab/material.hpp"

#include <algorithm>

namespace pdlab {

MaterialField::MaterialField(std::unique_ptr<GradientLaw> law, int axis, double extent, PropsSpec from,
                             PropsSpec to, double low)
    : base_{std::move(law), axis, low, extent, from, to} {}

void MaterialField::add_region(std::unique_ptr<Shape> where, std::unique_ptr<GradientLaw> law, int axis, double low,
                               double extent, PropsSpec from, PropsSpec to) {
  regions_.emplace_back(std::move(where), Law{std::move(law), axis, low, extent, from, to});
}

MaterialProps MaterialField::at(double x, double y) const {
  for (auto r = regions_.rbegin(); r != regions_.rend(); ++r)
    if (r->first->contains(x, y)) return r->second.at(x, y);
  return base_.at(x, y);
}

int32_t MaterialField::region_at(double x, double y) const {
  for (size_t r = regions_.size(); r-- > 0;)
    if (regions_[r].first->contains(x, y)) return static_cast<int32_t>(r);
  return -1;
}

MaterialProps MaterialField::Law::at(double x, double y) const {
  const GradientLaw& g = *law;
  const double t = extent > 0 ? std::clamp(((axis == 0 ? x : y) - low) / extent, 0.0, 1.0) : 0.0;
  MaterialProps p;
  p.E = g.value(from.E, to.E, t);
  p.rho = g.value(from.rho, to.rho, t);
  if (from.K_IC) {
    const double K = g.value(*from.K_IC, *to.K_IC, t);
    p.G0 = K * K / p.E;  // plane stress, G0 = K_IC^2 / E (paper eq. 17 note)
  } else {
    p.G0 = g.value(*from.G0, *to.G0, t);
  }
  return p;
}

}  // namespace pdlab
