// Time integrators are plugins: they advance a System's state (State::y(): u and v of the held
// points) to a stop time. After every accepted step they break bonds on the accepted
// displacement (System::break_bonds, or a pass that breaks and evaluates:
// System::break_and_accelerate, System::fused_verlet_step) and then call System::step_accepted,
// which sets the motion loads' prescribed u and v on their points (System::enforce_motion) and
// then runs the after-step hook (System::set_after_step: the driver's observers). The driver
// (run.cpp) never knows which integrator runs. Fixed-step methods derive from
// FixedStepIntegrator, which owns the time grid and the landing on stop times; they write one
// step.
#pragma once
#include <cmath>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"

namespace pdlab {

// A column of history.csv that an integrator fills itself (quasi_static: the iterations and the
// residual of the last equilibrium), written after the observers' columns.
struct SolverColumn {
  std::string name, unit;
  std::function<double()> value;
  bool integer = false;
};

class Integrator {
public:
  virtual ~Integrator() = default;
  // dt: the step from [time] (fixed-step methods) or the initial step (adaptive ones).
  virtual void init(System& sys, double t0, double dt) = 0;
  // Advance to exactly t_stop (the last step is shortened to land on it).
  virtual void advance_to(double t_stop) = 0;
  virtual double time() const = 0;
  virtual long steps() const = 0;
  // steps, rejected steps, rhs evaluations, step sizes...
  virtual nlohmann::json stats() const = 0;

  // Checkpoints (checkpoint.hpp). An integrator that can continue bit-identically from a saved
  // state says so and saves what it holds beyond the System's state and counters (which the
  // checkpoint observer saves, checkpointing.cpp): its scalars in `scalars` (JSON numbers
  // round-trip doubles exactly) and its arrays in `arrays`. save_state is called between accepted
  // steps (from the after-step hook, or after advance_to); restore_state after init(), both inside
  // System::restore, on a System whose state and broken flags are already restored. Integrators that
  // cannot restart keep these defaults, and the driver refuses --checkpoint-interval / --resume.
  virtual bool can_checkpoint() const { return false; }
  // Runs over MPI ranks (docs/scaling.md): an integrator that advances a decomposed System (its
  // state holds the held points, ghosts included, and every global quantity is a reduction) says
  // so; the driver refuses the others under mpirun.
  virtual bool can_decompose() const { return false; }
  // An integrator that visits fixed values of t of its own (quasi_static: its load steps) names
  // them, in (0, end], the last one end: the run's stops are exactly these, each a history sample,
  // a snapshot taken at the first of them at or after each snapshot time. Empty (default): the
  // driver plans the stops (history_interval, snapshots, the motion loads' corners).
  virtual std::vector<double> fixed_stops(double /*end*/) const { return {}; }
  // Solves for equilibria of a load parameter t rather than integrating motion in time: v is 0 at
  // every accepted step, and the energy account's dynamic balance and guard do not apply to it.
  virtual bool quasi_static() const { return false; }
  // The work the loads did so far [J] where the integrator keeps its own account (quasi_static:
  // the trapezoid rule over its equilibria); nullopt where the energy observer integrates power.
  virtual std::optional<double> load_work() const { return std::nullopt; }
  // Its own history.csv columns (SolverColumn), read at every history sample.
  virtual std::vector<SolverColumn> history_columns() const { return {}; }
  virtual void save_state(nlohmann::json& /*scalars*/, std::vector<double>& /*arrays*/) const {}
  virtual void restore_state(const nlohmann::json& /*scalars*/, const std::vector<double>& /*arrays*/) {}
};

// The time grid of a fixed-step method: times are base + n dt (no accumulated rounding). A step
// that would end past a stop time, or within 1e-6 dt before it, is shortened (or stretched by at
// most 1e-6 dt) to land on it exactly; where that moved it off the grid, the grid restarts there.
struct FixedStepGrid {
  double dt = 0, base = 0, t = 0;
  long n = 0;  // steps since base
  // The end of the next step towards t_stop (> t).
  double next(double t_stop) const {
    const double t1 = base + static_cast<double>(n + 1) * dt;
    return t1 >= t_stop - 1e-6 * dt ? t_stop : t1;
  }
  // Moves to t1 = next(t_stop).
  void advance(double t1) {
    if (std::abs(t1 - (base + static_cast<double>(n + 1) * dt)) <= 1e-6 * dt) {
      ++n;
    } else {
      base = t1;
      n = 0;
    }
    t = t1;
  }
};

// A fixed-step integrator writes start() and step(); the base advances the grid to each stop
// time, counts the steps, calls System::step_accepted after each, and checkpoints the grid and the
// arrays held() names, so that a resumed run continues bit for bit.
class FixedStepIntegrator : public Integrator {
public:
  void init(System& sys, double t0, double dt) override {
    sys_ = &sys;
    grid_ = {dt, t0, t0, 0};
    steps_ = 0;
    start(t0);
  }
  void advance_to(double t_stop) override {
    System& S = *sys_;
    while (grid_.t < t_stop) {
      const double t1 = grid_.next(t_stop);
      step(grid_.t, t1);
      grid_.advance(t1);
      ++steps_;
      S.step_accepted(steps_, grid_.t);
    }
  }
  double time() const override { return grid_.t; }
  long steps() const override { return steps_; }
  nlohmann::json stats() const override {
    return {{"steps", steps_}, {"rejected_steps", 0}, {"rhs_evaluations", sys_ ? sys_->counters().rhs_evaluations : 0}};
  }
  bool can_checkpoint() const override { return true; }
  void save_state(nlohmann::json& s, std::vector<double>& arrays) const override {
    s = {{"t", grid_.t}, {"dt", grid_.dt}, {"base", grid_.base}, {"n", grid_.n}, {"steps", steps_}};
    const std::vector<double>* h = const_cast<FixedStepIntegrator*>(this)->held();
    arrays = h ? *h : std::vector<double>{};
  }
  void restore_state(const nlohmann::json& s, const std::vector<double>& arrays) override {
    std::vector<double>* h = held();
    if ((h ? h->size() : 0) != arrays.size()) throw std::runtime_error("checkpoint: integrator array of the wrong size");
    grid_.t = s.at("t").get<double>(), grid_.dt = s.at("dt").get<double>(), grid_.base = s.at("base").get<double>();
    grid_.n = s.at("n").get<long>(), steps_ = s.at("steps").get<long>();
    if (h) *h = arrays;
  }

protected:
  // Called by init on the state at t0 (e.g. to evaluate a(t0)).
  virtual void start(double /*t0*/) {}
  // One step of the state from t0 to t1 (h = t1 - t0, at most dt + 1e-6 dt).
  virtual void step(double t0, double t1) = 0;
  // What the method holds beyond System::state that its next step reads (velocity Verlet: a(n)).
  virtual std::vector<double>* held() { return nullptr; }
  System& system() const { return *sys_; }

private:
  System* sys_ = nullptr;
  FixedStepGrid grid_;
  long steps_ = 0;
};

}  // namespace pdlab
