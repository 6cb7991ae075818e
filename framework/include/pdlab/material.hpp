// Per-point material from a gradient law: E, rho and K_IC (or G0) between the values at the low
// and high end of the graded axis. Where K_IC is given, G0 = K_IC^2 / E (plane stress; the
// paper's eq. 17 note), with K_IC itself following the law.
#pragma once
#include <memory>

#include "pdlab/config.hpp"
#include "pdlab/model.hpp"
#include "pdlab/plugins.hpp"

namespace pdlab {

class MaterialField {
public:
  MaterialField(std::unique_ptr<GradientLaw> law, int axis, double extent, PropsSpec from, PropsSpec to);
  MaterialProps at(double x, double y) const;
  const GradientLaw& law() const { return *law_; }

private:
  std::unique_ptr<GradientLaw> law_;
  int axis_;  // 0 = x, 1 = y
  double extent_;
  PropsSpec from_, to_;
};

}  // namespace pdlab
