// Per-point material from a gradient law (material.hpp).
#include "pdlab/material.hpp"

#include <algorithm>

namespace pdlab {

MaterialField::MaterialField(std::unique_ptr<GradientLaw> law, int axis, double extent, PropsSpec from,
                             PropsSpec to)
    : law_(std::move(law)), axis_(axis), extent_(extent), from_(from), to_(to) {}

MaterialProps MaterialField::at(double x, double y) const {
  const double t = std::clamp((axis_ == 0 ? x : y) / extent_, 0.0, 1.0);
  MaterialProps p;
  p.E = law_->value(from_.E, to_.E, t);
  p.rho = law_->value(from_.rho, to_.rho, t);
  if (from_.K_IC) {
    const double K = law_->value(*from_.K_IC, *to_.K_IC, t);
    p.G0 = K * K / p.E;  // plane stress, G0 = K_IC^2 / E (paper eq. 17 note)
  } else {
    p.G0 = law_->value(*from_.G0, *to_.G0, t);
  }
  return p;
}

}  // namespace pdlab
