// The force model of a System (system.hpp): the right-hand-side plugin and the plugins it was set
// up with (material field, micromodulus kernel, bond rule, failure rule), behind the four
// operations the framework asks of it: evaluate, break, energy, stable step. The System calls
// these on its state and counts and times them (System::acceleration, break_bonds, ...); tests
// and benchmarks may call them directly on a u of their own, which counts nothing.
#pragma once
#include <memory>
#include <vector>

#include "pdlab/material.hpp"
#include "pdlab/plugins.hpp"

namespace pdlab {

class ForceModel {
public:
  RightHandSide::Capabilities capabilities() const { return rhs_->capabilities(); }
  // a = the model's internal accelerations at u (its precompute pass first where it has one); no
  // loads, no breaking.
  void evaluate(const double* u, double* a) {
    if (rhs_->capabilities().precompute) rhs_->precompute(u);
    rhs_->acceleration(u, a);
  }
  // Breaks every intact, breakable bond past its limit at u (twins together); returns the
  // directed bonds broken.
  size_t break_bonds(const double* u) { return rhs_->break_bonds(u); }
  // break_bonds(u) then evaluate(u, a), in one pass where the model fuses them.
  size_t break_and_evaluate(const double* u, double* a) {
    if (rhs_->capabilities().fused_break_force) return rhs_->break_and_accelerate(u, a);
    const size_t nb = rhs_->break_bonds(u);
    evaluate(u, a);
    return nb;
  }
  // Strain energy density per point at u [J/m^3].
  void energy_density(const double* u, double* W) const { rhs_->strain_energy_density(u, W); }
  // Per point sum_j V_j c_ij / |xi_ij|: the stiffness the Silling-Askari stable step reads
  // (System::stable_dt adds the loads' and takes the minimum over the points).
  void stiffness_sum(std::vector<double>& k) const { rhs_->stiffness_sum(k); }

  // The plugins themselves, for what only they know (wave speed, their per-bond arrays, their
  // fields) and for tests that call a pass on its own.
  const RightHandSide& rhs() const { return *rhs_; }
  RightHandSide& rhs() { return *rhs_; }
  const MaterialField& material() const { return *material_; }
  const MicromodulusKernel& kernel() const { return *kernel_; }
  const BondRule& rule() const { return *rule_; }
  const BondFailure& failure() const { return *failure_; }

private:
  friend class System;  // the builder
  std::unique_ptr<MaterialField> material_;
  std::unique_ptr<MicromodulusKernel> kernel_;
  std::unique_ptr<BondRule> rule_;
  std::unique_ptr<BondFailure> failure_;
  std::unique_ptr<RightHandSide> rhs_;
};

}  // namespace pdlab
