// Quasi-static solves: [time] integrator = "quasi_static". The load parameter t runs over
// load_steps equally spaced values t_k = k end / load_steps (k = 1..load_steps), and at each the
// loads' histories are read at t_k and the body is brought to static equilibrium,
//   F(u) = (internal force density) + (applied force density) = 0   on every free component,
// the components a motion load prescribes held at its u(t_k). Method (method = "adr"): adaptive
// dynamic relaxation (Kilic & Madenci 2010, Theor. Appl. Fract. Mech. 53, 194-204), a damped
// explicit iteration in a pseudo-time of unit step with a fictitious diagonal density Lambda:
//   v(1/2)   = F(0) / (2 Lambda)                                       (from rest)
//   v(n+1/2) = ((2 - c_n) v(n-1/2) + 2 F(n) / Lambda) / (2 + c_n),    u(n+1) = u(n) + v(n+1/2)
//   c_n      = 2 sqrt(u^T K_n u / u^T u),  K_n,kk = -(F_k(n) - F_k(n-1)) / (Lambda_k v_k(n-1/2))
// (Rayleigh's quotient of the local diagonal stiffness; c_n = 0 where it is negative, at most 2).
// Lambda_k is twice the density that makes a unit step stable by the Silling & Askari (2005)
// estimate the explicit integrators use, Lambda_i = sum_j C_ij V_j + k_i / 2 (the model's
// stiffness sum, a spring's k_i), the Gerschgorin bound of Kilic & Madenci's eq. (19) with room
// for the state-based model's second neighbours.
//
// Converged where the largest residual force density of a point, |F_i|, is at most `tolerance`
// times the largest applied one: the force loads' |b_i| and the motion loads' reactions
// |R_i| / V_i at that iterate (where both are zero, as when a load returns to zero, the largest
// applied force density of the run so far; a body never loaded is left as it stands).
// Breaking (docs/model.md): relax to equilibrium, break the bonds over their limit on that state,
// relax again, until a relaxation ends with nothing to break; then the next load step.
// After each load step the velocities are set to zero (the kinetic energy of an equilibrium) and
// the observers run (System::after_step) on the equilibrium. System::step_accepted is not called:
// it would set the prescribed components' velocity to the motion's rate, which has no meaning here.
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"

namespace pdlab {
namespace {

// Everything this solver reads of the System beyond its integrator calls (acceleration,
// break_bonds, enforce_motion, after_step), in one place: the points' density, the stiffness sums
// and the loads' points, prescribed components and force densities.
struct SystemReads {
  // Per component k = 2 i + c: the real density rho_i, the fictitious Lambda_i, and whether the
  // component is free (no motion load prescribes it).
  static void setup(const System& S, std::vector<double>& rho, std::vector<double>& lam, std::vector<uint8_t>& free) {
    const size_t n = S.n();
    std::vector<double> ksum, k;
    S.model().stiffness_sum(ksum);
    for (const auto& L : S.loads()) {
      k.resize(L.idx.size());
      if (L.prescribed || !L.load->stiffness({L.idx, S.points(), S.u(), S.v()}, k.data())) continue;
      for (size_t q = 0; q < L.idx.size(); ++q) ksum[L.idx[q]] += 0.5 * k[q];
    }
    const double kmax = *std::max_element(ksum.begin(), ksum.end());
    rho.assign(2 * n, 0.0), lam.assign(2 * n, 0.0), free.assign(2 * n, 1);
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < 2; ++c) {
        rho[2 * i + c] = S.points().rho[i];
        lam[2 * i + c] = ksum[i] > 0 ? ksum[i] : (kmax > 0 ? kmax : 1.0);  // a point with no bonds: any mass
      }
    for (const auto& L : S.loads())
      for (uint32_t i : L.idx)
        for (int c = 0; c < 2; ++c)
          if (L.prescribed >> c & 1) free[2 * i + c] = 0;
  }
  // The loads' force on every component at t [N], G[2 i + c]: the force loads' b V (springs
  // excluded: their work is stored, not external) and the motion loads' reactions of the last
  // evaluation.
  static void load_forces(const System& S, double t, std::vector<double>& G, std::vector<double>& buf) {
    G.assign(2 * S.n(), 0.0);
    for (const auto& L : S.loads())
      if (L.prescribed)
        for (size_t q = 0; q < L.idx.size(); ++q)
          for (int c = 0; c < 2; ++c) G[2 * L.idx[q] + c] += L.reaction[2 * q + c];
    for_each_force_density(S, t, buf, [&](uint32_t i, double bx, double by) {
      G[2 * i] += bx * S.points().vol[i], G[2 * i + 1] += by * S.points().vol[i];
    });
  }
  // Calls f(i, bx, by) with the force density b [N/m^3] of each point of each force load at t
  // (springs excluded: their force is a reaction of the state, their work stored).
  template <class F>
  static void for_each_force_density(const System& S, double t, std::vector<double>& buf, F&& f) {
    for (const auto& L : S.loads()) {
      if (L.prescribed || L.load->stores_energy()) continue;
      buf.resize(2 * L.idx.size());
      double factor = 1;
      if (!L.load->force_density(t, {L.idx, S.points(), S.u(), S.v()}, buf.data(), factor)) continue;
      for (size_t q = 0; q < L.idx.size(); ++q) f(L.idx[q], buf[2 * q] * factor, buf[2 * q + 1] * factor);
    }
  }
  // The largest applied force density of a point at t [N/m^3]: the force loads' (springs, whose
  // force is a reaction of the state, excluded) and the motion loads' reactions per volume from the
  // last evaluation.
  static double applied(const System& S, double t, std::vector<double>& buf, bool reactions = true) {
    double best = 0;
    for (const auto& L : S.loads())
      if (L.prescribed && reactions)
        for (size_t q = 0; q < L.idx.size(); ++q)
          best = std::max(best, std::hypot(L.reaction[2 * q], L.reaction[2 * q + 1]) / S.points().vol[L.idx[q]]);
    for_each_force_density(S, t, buf, [&](uint32_t, double bx, double by) { best = std::max(best, std::hypot(bx, by)); });
    return best;
  }
};

class QuasiStatic final : public Integrator {
public:
  QuasiStatic(long load_steps, double tolerance, long max_iterations)
      : load_steps_(load_steps), tol_(tolerance), max_it_(max_iterations) {}

  void init(System& sys, double t0, double) override {
    sys_ = &sys;
    end_ = sys.config().time.end;
    t_ = t0;
    SystemReads::setup(sys, rho_, lam_, free_);
    a_.assign(rho_.size(), 0.0), F_.assign(rho_.size(), 0.0), Fp_.assign(rho_.size(), 0.0), vh_.assign(rho_.size(), 0.0);
    // The state at t0 in equilibrium with the loads there, where they act: the undeformed body
    // with no force and no prescribed displacement is one already (its forces are round-off, and
    // so are the reactions they give, which would be the scale of the tolerance).
    sys.enforce_motion(t0);
    const double* u = sys.u();
    const bool moved = std::any_of(u, u + 2 * sys.n(), [](double x) { return x != 0; });
    if (moved || SystemReads::applied(sys, t0, buf_, false) > 0) solve(t0, false);
    std::fill(sys.v(), sys.v() + 2 * sys.n(), 0.0);
    work_ = 0;  // the work counts from the state at t0 on
    u_prev_.clear();
    account_work(t0);
    work_ = 0;
  }

  void advance_to(double t_stop) override {
    while (steps_ < load_steps_) {
      const double t1 = load_time(steps_ + 1);
      if (t1 > t_stop * (1 + 1e-12) + 1e-300) break;
      solve(t1, true);
      ++steps_;
      t_ = t1;
      System& S = *sys_;
      S.equilibrium_accepted(steps_, t_);
    }
  }

  double time() const override { return t_; }
  long steps() const override { return steps_; }

  std::vector<double> fixed_stops(double end) const override {
    std::vector<double> t;
    for (long k = 1; k <= load_steps_; ++k) t.push_back(k == load_steps_ ? end : end * static_cast<double>(k) / load_steps_);
    return t;
  }
  bool quasi_static() const override { return true; }
  std::optional<double> load_work() const override { return work_; }

  std::vector<SolverColumn> history_columns() const override {
    return {{"iterations", "1", [this] { return static_cast<double>(last_.iterations); }, true},
            {"residual", "1", [this] { return last_.residual; }, false}};
  }

  nlohmann::json stats() const override {
    nlohmann::json its = nlohmann::json::array(), res = nlohmann::json::array(), rel = nlohmann::json::array(),
                   br = nlohmann::json::array();
    long total = 0;
    for (const auto& r : record_)
      its.push_back(r.iterations), res.push_back(r.residual), rel.push_back(r.relaxations), br.push_back(r.broken),
          total += r.iterations;
    return {{"method", "adr"}, {"load_steps", steps_}, {"steps", steps_}, {"rejected_steps", 0},
            {"tolerance", tol_}, {"iterations", total}, {"rhs_evaluations", sys_ ? sys_->counters().rhs_evaluations : 0},
            {"iterations_per_step", its}, {"residual_per_step", res}, {"relaxations_per_step", rel},
            {"broken_bonds_per_step", br}};
  }

private:
  struct StepRecord {
    long iterations = 0, relaxations = 0;
    double residual = 0;  // largest |F_i| / largest applied, at the equilibrium
    size_t broken = 0;    // directed bonds broken during the step
  };

  double load_time(long k) const { return k == load_steps_ ? end_ : end_ * static_cast<double>(k) / load_steps_; }

  // One load step at t: the prescribed motions set, then relax / break until nothing breaks.
  void solve(double t, bool record) {
    System& S = *sys_;
    S.enforce_motion(t);
    StepRecord rec;
    for (;;) {
      rec.residual = relax(t, rec.iterations, record ? steps_ + 1 : 0);
      ++rec.relaxations;
      const size_t nb = S.break_bonds(t, S.u());
      rec.broken += nb;
      if (nb == 0) break;
    }
    std::fill(S.v(), S.v() + 2 * S.n(), 0.0);
    account_work(t);
    last_ = rec;
    if (record) record_.push_back(rec);
  }

  // The loads' work from the last equilibrium to this one, 1/2 (G_prev + G) . (u - u_prev).
  void account_work(double t) {
    const System& S = *sys_;
    SystemReads::load_forces(S, t, G_, buf_);
    const double* u = S.u();
    if (u_prev_.empty()) u_prev_.assign(u, u + G_.size()), G_prev_.assign(G_.size(), 0.0);
    double w = 0;
    for (size_t k = 0; k < G_.size(); ++k) w += 0.5 * (G_prev_[k] + G_[k]) * (u[k] - u_prev_[k]);
    work_ += w;
    u_prev_.assign(u, u + G_.size());
    std::swap(G_, G_prev_);
  }

  // F = rho a on the free components, 0 on the prescribed ones; returns max_i |F_i|.
  double forces(double t) {
    System& S = *sys_;
    S.acceleration(t, S.u(), a_.data());
    const size_t n = S.n();
    double r = 0;
    for (size_t i = 0; i < n; ++i) {
      const size_t k = 2 * i;
      F_[k] = free_[k] ? rho_[k] * a_[k] : 0.0;
      F_[k + 1] = free_[k + 1] ? rho_[k + 1] * a_[k + 1] : 0.0;
      r = std::max(r, std::hypot(F_[k], F_[k + 1]));
    }
    return r;
  }

  // c_n from Rayleigh's quotient of the local diagonal stiffness (header comment).
  double damping() const {
    const double* u = sys_->u();
    double num = 0, den = 0;
    for (size_t k = 0; k < F_.size(); ++k) {
      if (!free_[k]) continue;
      den += u[k] * u[k];
      if (vh_[k] != 0) num += u[k] * u[k] * (-(F_[k] - Fp_[k]) / (lam_[k] * vh_[k]));
    }
    if (!(num > 0 && den > 0)) return 0.0;
    return std::min(2.0 * std::sqrt(num / den), 2.0);
  }

  // ADR at t from the state as it stands, from rest; returns the residual ratio at convergence
  // and adds the iterations to `iterations`. Throws when max_iterations pass without it.
  double relax(double t, long& iterations, long step) {
    System& S = *sys_;
    double* u = S.u();
    double r = forces(t), ref = SystemReads::applied(S, t, buf_);
    for (long n = 0;; ++n) {
      ref_max_ = std::max(ref_max_, ref);
      const double scale = ref > 0 ? ref : ref_max_;
      if (scale == 0) return 0.0;  // never loaded: the state as it stands (u = 0, F = 0 to round-off)
      if (!std::isfinite(r)) throw UnstableError(fmt::format("quasi_static: the residual force is not finite at load step {}, t = {:.6g}", step, t), step, t);
      if (r <= tol_ * scale) return scale > 0 ? r / scale : 0.0;
      if (iterations >= max_it_)
        throw std::runtime_error(fmt::format(
            "quasi_static: load step {} (t = {:.6g}) did not converge: residual {:.3g} of the applied force density after {} "
            "iterations, tolerance {:.3g}; raise time.quasi_static.max_iterations or load_steps",
            step, t, r / scale, iterations, tol_));
      const double c = n == 0 ? 0.0 : damping();
      for (size_t k = 0; k < F_.size(); ++k) {
        if (!free_[k]) continue;
        vh_[k] = n == 0 ? F_[k] / (2 * lam_[k]) : ((2 - c) * vh_[k] + 2 * F_[k] / lam_[k]) / (2 + c);
        u[k] += vh_[k];
      }
      std::swap(F_, Fp_);
      r = forces(t);
      ref = SystemReads::applied(S, t, buf_);
      ++iterations;
    }
  }

  System* sys_ = nullptr;
  long load_steps_;
  double tol_;
  long max_it_;
  double end_ = 0, t_ = 0;
  double ref_max_ = 0;  // the largest applied force density of any iterate so far [N/m^3]
  long steps_ = 0;
  std::vector<double> rho_, lam_, a_, F_, Fp_, vh_, buf_;
  std::vector<double> G_, G_prev_, u_prev_;  // the loads' forces now and at the last equilibrium, u there
  double work_ = 0;                          // the loads' work over the equilibria so far [J]
  std::vector<uint8_t> free_;
  StepRecord last_;
  std::vector<StepRecord> record_;
};

// Loads a quasi-static run cannot hold: a velocity (a rate, with no meaning at an equilibrium).
void check_loads(const ParamValues&, const ExperimentConfig& c, Section&) {
  for (size_t k = 0; k < c.loads.size(); ++k)
    if (const LoadSpec& l = c.loads[k]; l.kind == "velocity" || l.kind == "initial_velocity")
      throw InputError(c.file, l.line, fmt::format("load[{}].kind", k),
                       fmt::format("expected a force or displacement load in a quasi-static run (time.integrator = "
                                   "\"quasi_static\" solves for equilibria, where a velocity has no meaning), got \"{}\"",
                                   l.kind));
}

}  // namespace

void register_quasi_static() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "method", .kind = K::String, .default_value = "adr", .unit = "",
       .doc = "adr: adaptive dynamic relaxation (Kilic & Madenci 2010)", .choices = {"adr"}},
      {.name = "load_steps", .kind = K::Integer, .default_value = "10", .unit = "1",
       .doc = "equilibria at t = k end / load_steps, k = 1..load_steps (the loads' history read there)", .min = 1.0},
      {.name = "tolerance", .kind = K::Real, .default_value = "1e-4", .unit = "1",
       .doc = "largest residual force density of a point over the largest applied one", .min = 0.0, .max = 1.0,
       .min_exclusive = true},
      {.name = "max_iterations", .kind = K::Integer, .default_value = "200000", .unit = "1",
       .doc = "ADR iterations per load step (all its relaxations) before the run fails", .min = 1.0},
  };
  Registry<Integrator>::instance().add(
      {.name = "quasi_static",
       .summary = "quasi-static load steps, each relaxed to equilibrium (adaptive dynamic relaxation); bonds break between equilibria",
       .citation = "Kilic & Madenci 2010, Theor. Appl. Fract. Mech. 53",
       .params = std::move(params),
       .make = [](const ParamValues& p) {
         return std::make_unique<QuasiStatic>(p.integer("load_steps"), p.real("tolerance"), p.integer("max_iterations"));
       },
       .check = check_loads});
}
}  // namespace pdlab
