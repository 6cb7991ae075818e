// Time integrators are plugins: they advance a System's state to a stop time, calling
// System::break_bonds and System::after_step after every accepted step. The driver
// (simulation.cpp) never knows which integrator runs.
#pragma once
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
};

}  // namespace pdlab
