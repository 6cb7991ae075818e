// Time integrators are plugins: they advance a System's state to a stop time, calling
// System::break_bonds and System::after_step after every accepted step. The driver
// (simulation.cpp) never knows which integrator runs.
#pragma once
#include <vector>

#include <nlohmann/json.hpp>

#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"

namespace pdlab {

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
  // state says so and saves what it holds beyond System::state (which the driver saves): its
  // scalars in `scalars` (JSON numbers round-trip doubles exactly) and its arrays in `arrays`.
  // save_state is called between accepted steps (from System::after_step or after advance_to);
  // restore_state after init() on a System whose state is already restored. Integrators that
  // cannot restart keep these defaults, and the driver refuses --checkpoint-interval / --resume.
  virtual bool can_checkpoint() const { return false; }
  virtual void save_state(nlohmann::json& /*scalars*/, std::vector<double>& /*arrays*/) const {}
  virtual void restore_state(const nlohmann::json& /*scalars*/, const std::vector<double>& /*arrays*/) {}
};

}  // namespace pdlab
