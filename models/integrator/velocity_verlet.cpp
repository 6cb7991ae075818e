// Velocity Verlet, fixed step (Ha & Bobaru 2010, as in the paper's Sec. 4.3):
//   v(n+1/2) = v(n) + dt/2 a(n);  u(n+1) = u(n) + dt v(n+1/2);
//   break bonds at u(n+1);  a(n+1) = a(t(n+1), u(n+1));  v(n+1) = v(n+1/2) + dt/2 a(n+1).
// Bonds break on the accepted displacement before the new force is computed, so a bond stretched
// past s0 carries no force from that step on. Where the right-hand side offers it, the whole step
// is folded into the model's pass over the points (System::fused_verlet_step), bit for bit the
// same as the operations below in turn. The time grid and the landing on stop times are
// FixedStepIntegrator's.
#include "pdlab/finite.hpp"
#include "pdlab/integrator.hpp"

namespace pdlab {
namespace {
class VelocityVerlet final : public FixedStepIntegrator {
public:
  // Decomposed: each acceleration fills the ghosts of u from their owners (System::acceleration).
  bool can_decompose() const override { return true; }

protected:
  void start(double t0) override {
    System& S = system();
    a_.assign(2 * S.n(), 0.0);
    S.acceleration(t0, S.u(), a_.data());
  }

  void step(double t0, double t1) override {
    System& S = system();
    const double h = t1 - t0, half = 0.5 * h;
    double* a = a_.data();
    if (S.fused_verlet_step(t1, half, h, half, a)) return;
    double* u = S.u();
    double* v = S.v();
    const long m = static_cast<long>(2 * S.n());
    uint32_t bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad)
    for (long k = 0; k < m; ++k) {
      v[k] += half * a[k];
      u[k] += h * v[k];
      bad |= nonfinite_bit(u[k]);
    }
    S.break_and_accelerate(t1, u, a);
#pragma omp parallel for schedule(static) reduction(| : bad)
    for (long k = 0; k < m; ++k) {
      v[k] += half * a[k];
      bad |= nonfinite_bit(v[k]);
    }
    S.set_state_check(bad != 0);
  }

  // a(n): with the grid, all a bit-identical restart needs beyond System::state.
  std::vector<double>* held() override { return &a_; }

private:
  std::vector<double> a_;
};
}  // namespace

void register_velocity_verlet() {
  Registry<Integrator>::instance().add({"velocity_verlet", "velocity Verlet, fixed step (symplectic, order 2)",
                                        "Ha & Bobaru 2010", {},
                                        [](const ParamValues&) { return std::make_unique<VelocityVerlet>(); }});
}
}  // namespace pdlab
