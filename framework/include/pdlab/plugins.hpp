// The plugin interfaces. Each family has one small virtual hook, called at set-up only: plugins
// fill plain arrays, and the step loop never calls a plugin per bond.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "pdlab/model.hpp"
#include "pdlab/registry.hpp"

namespace pdlab {

// Micromodulus kernel: c(xi) = c0 * shape(|xi| / delta). The calibration constant c0 and the
// critical stretch follow from the shape's moments (framework/src/micromodulus.cpp).
class MicromodulusKernel {
public:
  virtual ~MicromodulusKernel() = default;
  virtual double shape(double q) const = 0;  // q = |xi| / delta in [0, 1]
};

// Gradient law: a property between its value at the low end (t = 0) and the high end (t = 1)
// of the graded axis.
class GradientLaw {
public:
  virtual ~GradientLaw() = default;
  virtual double value(double at_from, double at_to, double t) const = 0;
};

// Bond rule: one modulus and one fracture energy for a bond between two points (paper Sec. 3).
struct BondProps {
  double E = 0, G0 = 0;
};
class BondRule {
public:
  virtual ~BondRule() = default;
  // `mid` is the material at the bond's midpoint, evaluated only if needs_midpoint().
  virtual BondProps combine(const MaterialProps& a, const MaterialProps& b,
                            const MaterialProps& mid) const = 0;
  virtual bool needs_midpoint() const { return false; }
};

class MaterialField;
struct Discretization;

// A PD right-hand side: internal-force accelerations for given displacements, bond breaking as a
// separate post-step operation, and the energy density it implies.
class RightHandSide {
public:
  virtual ~RightHandSide() = default;
  struct SetupContext {
    const Points& points;
    BondFamily& bonds;
    double horizon;
    const MaterialField& material;
    const MicromodulusKernel& kernel;
    const BondRule& rule;
  };
  virtual void setup(const SetupContext& ctx) = 0;
  // a[2i], a[2i+1] = internal force density / rho_i (loads are added by the System).
  virtual void acceleration(const double* u, double* a) const = 0;
  // Break every intact, breakable bond stretched past s0; returns how many directed bonds broke.
  // A broken bond k of row i gets broken[k] = 1, kf[k] = 0 and row_broke[i] = 1 (BondFamily).
  // `near_tip` marks points within a horizon of a pre-crack tip; *tip_break is set when one of
  // them lost a bond.
  virtual size_t break_bonds(const double* u, const std::vector<uint8_t>& near_tip, bool* tip_break) = 0;
  // break_bonds(u) followed by acceleration(u, a) in one pass over the bonds, for integrators
  // whose post-step point is also their next force evaluation (velocity Verlet). Same results.
  virtual size_t break_and_accelerate(const double* u, double* a, const std::vector<uint8_t>& near_tip,
                                      bool* tip_break) {
    const size_t nb = break_bonds(u, near_tip, tip_break);
    acceleration(u, a);
    return nb;
  }
  // Optional: one velocity-Verlet step with its point updates folded into the model's own passes
  // over the points (System::verlet_step calls it):
  //   v += kick0 a;  u += drift v;  [fracture: break_bonds(u)];  a = acceleration(u);  v += kick1 a
  // for every point, a being the model's own acceleration (the System then redoes the closing
  // kick of the points under loads), and with W set the strain energy density of the new u after
  // this step's breaks. Sets broken, tip_break as break_bonds does, and nonfinite when a new u or
  // v is NaN or Inf. The result must equal those operations done one after the other, bit for bit.
  // A model that does not fuse keeps this default (false), and the System runs them in turn.
  struct VerletStep {
    double* u;  // in u(n), out u(n+1)
    double* v;  // in v(n), out v(n+1)
    double* a;  // in a(n), out a(n+1)
    double kick0, drift, kick1;
    bool fracture;
    const std::vector<uint8_t>* near_tip;
    double* W;  // nullptr: no energy wanted
    size_t broken = 0;
    bool tip_break = false, nonfinite = false;
  };
  virtual bool verlet_step(VerletStep& /*step*/) { return false; }
  // Strain energy density per point [J/m^3].
  virtual void strain_energy_density(const double* u, double* W) const = 0;
  // sum_j V_j c_ij / |xi_ij| per point, for the Silling-Askari stable step.
  virtual void stiffness_sum(std::vector<double>& out) const = 0;
};

}  // namespace pdlab
