// Velocity Verlet, fixed step (Ha & Bobaru 2010, as in the paper's Sec. 4.3):
//   v(n+1/2) = v(n) + dt/2 a(n);  u(n+1) = u(n) + dt v(n+1/2);
//   break bonds at u(n+1);  a(n+1) = a(t(n+1), u(n+1));  v(n+1) = v(n+1/2) + dt/2 a(n+1).
// Bonds break on the accepted displacement before the new force is computed, so a bond stretched
// past s0 carries no force from that step on. The last step before a stop time is shortened to
// land on it exactly.
#include <cmath>
#include <stdexcept>

#include "pdlab/integrator.hpp"

namespace pdlab {
namespace {
class VelocityVerlet final : public Integrator {
public:
  void init(System& sys, double t0, double dt) override {
    sys_ = &sys;
    t_ = base_ = t0;
    n_ = 0;
    dt_ = dt;
    a_.assign(2 * sys.n(), 0.0);
    sys.acceleration(t_, sys.u(), a_.data());
  }

  void advance_to(double t_stop) override {
    System& S = *sys_;
    double* a = a_.data();
    while (t_ < t_stop) {
      // Times are base + n dt (no accumulated rounding). A step that would pass t_stop by more
      // than 1e-6 dt is shortened to land on it, and the grid restarts there.
      double t1 = base_ + static_cast<double>(n_ + 1) * dt_;
      bool on_grid = true;
      if (t1 >= t_stop - 1e-6 * dt_) {
        on_grid = std::abs(t1 - t_stop) <= 1e-6 * dt_;
        t1 = t_stop;
      }
      const double h = t1 - t_;
      const double half = 0.5 * h;
      // Kick, drift, break at u(n+1), a(n+1), kick: one pass over the bonds, with the point
      // updates folded into the model's passes over the points where it can.
      S.verlet_step(t1, half, h, half, a);
      t_ = t1;
      if (on_grid) {
        ++n_;
      } else {
        base_ = t1;
        n_ = 0;
      }
      ++steps_;
      if (S.after_step) S.after_step(steps_, t_, S.u(), S.v());
    }
  }

  double time() const override { return t_; }
  long steps() const override { return steps_; }
  nlohmann::json stats() const override {
    return {{"steps", steps_}, {"rejected_steps", 0}, {"rhs_evaluations", sys_ ? sys_->rhs_evaluations : 0}};
  }

  // The state beyond System::state: the time grid (t, base, n, dt), the step count and a(n), so
  // the next step is computed from exactly the numbers the uninterrupted run would use.
  bool can_checkpoint() const override { return true; }
  void save_state(nlohmann::json& s, std::vector<double>& arrays) const override {
    s = {{"t", t_}, {"dt", dt_}, {"base", base_}, {"n", n_}, {"steps", steps_}};
    arrays = a_;
  }
  void restore_state(const nlohmann::json& s, const std::vector<double>& arrays) override {
    if (arrays.size() != a_.size()) throw std::runtime_error("checkpoint: acceleration array of the wrong size");
    t_ = s.at("t").get<double>(), dt_ = s.at("dt").get<double>(), base_ = s.at("base").get<double>();
    n_ = s.at("n").get<long>(), steps_ = s.at("steps").get<long>();
    a_ = arrays;
  }

private:
  System* sys_ = nullptr;
  double t_ = 0, dt_ = 0, base_ = 0;
  long n_ = 0;  // steps since base_
  long steps_ = 0;
  std::vector<double> a_;
};
}  // namespace

void register_velocity_verlet() {
  Registry<Integrator>::instance().add({"velocity_verlet", "velocity Verlet, fixed step (symplectic, order 2)",
                                        "Ha & Bobaru 2010", {},
                                        [](const ParamValues&) { return std::make_unique<VelocityVerlet>(); }});
}
}  // namespace pdlab
