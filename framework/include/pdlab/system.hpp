// The assembled problem an integrator advances: points, bonds, loads, and the state
// y = [u (2n), v (2n)], interleaved (x, y) per point. Built once from an ExperimentConfig.
// The right-hand side is u'' = a(t, u): the PD plugin's internal accelerations plus body forces
// from traction loads; points under a prescribed velocity get a = v0 * d factor/dt instead.
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "pdlab/config.hpp"
#include "pdlab/material.hpp"
#include "pdlab/model.hpp"
#include "pdlab/plugins.hpp"

namespace pdlab {

struct TractionLoad {
  std::vector<uint32_t> idx;
  double bx = 0, by = 0;  // body force density on each selected point [N/m^3]
  History history;
};

struct VelocityLoad {
  std::vector<uint32_t> idx;
  double vx = 0, vy = 0;  // [m/s]
  History history;
};

class System {
public:
  explicit System(const ExperimentConfig& cfg);

  const ExperimentConfig& config() const { return cfg_; }
  Points points;
  BondFamily bonds;
  double horizon = 0;
  std::unique_ptr<MaterialField> material;
  std::unique_ptr<MicromodulusKernel> kernel;
  std::unique_ptr<BondRule> rule;
  std::unique_ptr<RightHandSide> rhs_model;
  std::vector<TractionLoad> tractions;
  std::vector<VelocityLoad> velocities;
  std::vector<uint8_t> near_tip;      // within one horizon of a pre-crack tip
  std::vector<uint8_t> crack_seed;    // next to a pre-crack (the crack-tip search starts here)
  size_t precrack_bonds = 0;          // directed bonds removed by pre-cracks

  size_t n() const { return points.n; }
  std::vector<double> state;  // [u, v], 4n
  double* u() { return state.data(); }
  double* v() { return state.data() + 2 * points.n; }
  const double* u() const { return state.data(); }
  const double* v() const { return state.data() + 2 * points.n; }

  // Silling & Askari (2005): dt_i = sqrt(2 rho_i / sum_j V_j c_ij / |xi_ij|), minimum over points.
  double stable_dt() const;

  // --- what integrators call ---
  // a = u''(t, u). Counts one right-hand-side evaluation.
  void acceleration(double t, const double* u, double* a);
  // Post-step bond breaking on an accepted displacement field. Returns directed bonds broken.
  size_t break_bonds(double t, const double* u);
  // break_bonds(t, u) then acceleration(t, u, a), fused into one pass where the model can.
  void break_and_accelerate(double t, const double* u, double* a);
  // Called after every accepted step with the full state; observers (probes, work, fault checks)
  // hang here. Throws UnstableError to stop the run.
  std::function<void(long step, double t, const double* u, const double* v)> after_step;
  // Initial velocity of prescribed points, applied at t0.
  void apply_initial_velocity(double t0, double* v) const;

  // --- counters ---
  long rhs_evaluations = 0;
  size_t broken_directed = 0;  // by fracture (not pre-cracks)
  std::optional<double> initiation_time;
  bool damage_dirty = true;

  // --- fields (computed on demand) ---
  void damage(std::vector<double>& D) const;
  void strain_energy_density(std::vector<double>& W) const;
  double kinetic_energy() const;
  double strain_energy() const;
  // Power of the traction loads at time t for velocities v [W].
  double load_power(double t, const double* v) const;

  double current_time = 0;

private:
  void add_loads(double t, double* a) const;
  void record_breaks(double t, size_t nb, bool tip);
  ExperimentConfig cfg_;
};

}  // namespace pdlab
