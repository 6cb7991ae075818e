// Symplectic Euler, fixed step, order 1 (Hairer, Lubich & Wanner, Geometric Numerical
// Integration, 2006, Sec. I.1.2):  v(n+1) = v(n) + dt a(n);  u(n+1) = u(n) + dt v(n+1);
// break bonds at u(n+1);  a(n+1) = a(t(n+1), u(n+1)). The last step before a stop time is
// shortened to land on it. The docs/plugins.md walkthrough for an integrator.
#include "pdlab/integrator.hpp"

namespace pdlab {
namespace {
class SymplecticEuler final : public Integrator {
public:
  void init(System& sys, double t0, double dt) override {
    sys_ = &sys;
    t_ = t0;
    dt_ = dt;
    a_.assign(2 * sys.n(), 0.0);
    sys.acceleration(t_, sys.u(), a_.data());
  }

  void advance_to(double t_stop) override {
    System& S = *sys_;
    const long m = static_cast<long>(2 * S.n());
    double *u = S.u(), *v = S.v(), *a = a_.data();
    while (t_ < t_stop) {
      const double t1 = t_ + dt_ >= t_stop - 1e-6 * dt_ ? t_stop : t_ + dt_;
      const double h = t1 - t_;
#pragma omp parallel for schedule(static)
      for (long k = 0; k < m; ++k) {
        v[k] += h * a[k];
        u[k] += h * v[k];
      }
      S.break_and_accelerate(t1, u, a);  // break at u(n+1), then a(n+1)
      t_ = t1;
      ++steps_;
      if (S.after_step) S.after_step(steps_, t_, u, v);
    }
  }

  double time() const override { return t_; }
  long steps() const override { return steps_; }
  nlohmann::json stats() const override {
    return {{"steps", steps_}, {"rejected_steps", 0}, {"rhs_evaluations", sys_ ? sys_->rhs_evaluations : 0}};
  }

private:
  System* sys_ = nullptr;
  double t_ = 0, dt_ = 0;
  long steps_ = 0;
  std::vector<double> a_;
};
}  // namespace

void register_symplectic_euler() {
  Registry<Integrator>::instance().add({"symplectic_euler", "symplectic Euler, fixed step (order 1)",
                                        "Hairer, Lubich & Wanner 2006, Sec. I.1.2", {},
                                        [](const ParamValues&) { return std::make_unique<SymplecticEuler>(); }});
}
}  // namespace pdlab
