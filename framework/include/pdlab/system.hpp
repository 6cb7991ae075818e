// The assembled problem an integrator advances, built once from an ExperimentConfig and made of
// parts with one owner each: the discretization (discretization.hpp: points, material, bonds,
// lattice; fixed after set-up), the force model (force_model.hpp), the loads, the state
// (state.hpp: y = [u (2n), v (2n)], interleaved (x, y) per held point, and the broken flags) and
// the counters. The right-hand side is u'' = a(t, u): the PD plugin's internal accelerations plus
// the force loads' body force densities / rho (each load's per point, Load::force_density); the
// prescribed components of a motion load's points get its prescribed acceleration instead
// (Load::motion).
#pragma once
#include <atomic>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "pdlab/config.hpp"
#include "pdlab/decomposition.hpp"
#include "pdlab/discretization.hpp"
#include "pdlab/force_model.hpp"
#include "pdlab/error.hpp"
#include "pdlab/material.hpp"
#include "pdlab/model.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/state.hpp"

namespace pdlab {

// One [[load]] as the System applies it: the plugin, its points, and for motion loads the
// reaction that held each point on its path at the last evaluation (2 per point) [N].
struct LoadSlot {
  std::unique_ptr<Load> load;
  std::vector<uint32_t> idx;
  uint8_t prescribed = 0;        // Load::prescribed(): bit c, component c follows the load's motion
  bool stores_energy = false;    // Load::stores_energy(): its force's work is stored, not external
  std::vector<double> reaction;  // motion loads
  // What the load's per-point hooks fill at an evaluation, 2 per point (sized at set-up):
  // force loads the force density (`a`), motion loads the prescribed u, v, a.
  mutable std::vector<double> u, v, a;
};

// Why `cfg` cannot run decomposed over `ranks` (two or more) MPI ranks, as System's constructor
// refuses it there: an integrator other than velocity_verlet, a model with a precompute pass
// (state_based: its pass would need a second exchange per evaluation), fewer grid rows than
// ranks (fewer points than ranks for a body from a mesh or a point file). nullopt where it can.
std::optional<InputError> decomposition_refusal(const ExperimentConfig& cfg, int ranks);

class System {
public:
  // Builds every part from the configuration: the discretization (lattice, material, the
  // decomposition under mpirun, bonds, pre-cracks, unbreakable bonds), the force model set up on
  // it, the loads and a zero state. Throws InputError on a configuration it cannot build.
  explicit System(const ExperimentConfig& cfg);
  // Not copied or moved: the model and the state's views refer into it.
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  const ExperimentConfig& config() const { return cfg_; }

  // --- the parts: who owns what ---
  // The discretized body, fixed after construction (discretization.hpp).
  const Discretization& disc() const { return disc_; }
  // The force model over it (force_model.hpp). Its passes on the System's state go through the
  // calls below, which count and time them; a direct call on the facade counts nothing.
  const ForceModel& model() const { return model_; }
  ForceModel& model() { return model_; }
  // The state: u, v and the broken flags, with owned and held views (state.hpp). The integrator
  // writes u and v; the broken flags change only through the passes below, set_broken, restore.
  const State& state() const { return state_; }
  State& state() { return state_; }
  // This rank's counts (state.hpp); the whole body's are the total_* below.
  const Counters& counters() const { return counters_; }
  // The loads (one per [[load]] table) with their held points.
  const std::vector<LoadSlot>& loads() const { return loads_; }

  // Shorthands for the discretization's held points, their families, the horizon [m].
  const Points& points() const { return disc_.points(); }
  const BondFamily& bonds() const { return disc_.bonds(); }
  double horizon() const { return disc_.uniform_horizon(); }
  size_t n() const { return disc_.n(); }
  double* u() { return state_.u(); }
  double* v() { return state_.v(); }
  const double* u() const { return state_.u(); }
  const double* v() const { return state_.v(); }
  // Every point under a load, sorted, once each (held indices).
  const std::vector<uint32_t>& loaded_points() const { return load_points_; }

  // Silling & Askari (2005): dt_i = sqrt(2 rho_i / sum_j V_j c_ij / |xi_ij|), minimum over points;
  // a load with a stiffness k_i (a spring) adds k_i / 2 to the sum (system.cpp derives it).
  double stable_dt() const;

  // --- what integrators call ---
  // a = u''(t, u): the model's precompute pass (if it has one), its force pass, the loads.
  // Counts one right-hand-side evaluation.
  void acceleration(double t, const double* u, double* a);
  // Post-step bond breaking on an accepted displacement field. Returns directed bonds broken.
  size_t break_bonds(double t, const double* u);
  // break_bonds(t, u) then acceleration(t, u, a), fused into one pass where the model offers it.
  // Called on the accepted state at t (which stays as it is until the step's end).
  void break_and_accelerate(double t, const double* u, double* a);
  // One velocity-Verlet step of the state to t1 folded into the model's own pass over the points,
  // where the model offers it (RightHandSide::Capabilities::fused_verlet), a holding a(n) and then
  // a(n+1):  v += kick0 a;  u += drift v;  break bonds at u;  a = a(t1, u);  v += kick1 a.
  // Bit for bit the same as those operations in turn (velocity_verlet.cpp). Checks the new state
  // for NaN and Inf on the way. Returns false, having done nothing, where the model does not fuse
  // or the System is decomposed (the halo exchange comes between the drift and the force pass).
  bool fused_verlet_step(double t1, double kick0, double drift, double kick1, double* a);
  // An integrator that checked its new state for NaN/Inf on the way says what it found.
  void set_state_check(bool nonfinite) { state_check_ = nonfinite ? StateCheck::nonfinite : StateCheck::finite; }
  // Whether the step just taken checked its new state for NaN/Inf, and what it found. Reset by
  // the call: an observer that gets `unchecked` scans the state itself.
  enum class StateCheck { unchecked, finite, nonfinite };
  StateCheck take_state_check() {
    const StateCheck c = state_check_;
    state_check_ = StateCheck::unchecked;
    return c;
  }
  // The driver will sample the strain energy at the stop time t: the evaluation on the accepted
  // state there computes it in the same pass where the model can, and strain_energy() and
  // strain_energy_density() then use it until the next evaluation.
  void want_strain_energy_at(double t) { energy_wanted_t_ = t; }
  // What an integrator calls after every accepted step (t the step's end): the motion loads'
  // prescribed u and v are set on their points (enforce_motion), then the after-step hook runs
  // with the state as it now stands.
  void step_accepted(long step, double t);
  // What a quasi-static solver calls at each equilibrium: the after-step hook runs on the state as
  // it stands, the motion loads' points left where the solve put them (their velocities are the
  // solver's, zero at equilibrium, not the loads' rates).
  void equilibrium_accepted(long step, double t) {
    if (after_step_) after_step_(step, t, u(), v());
  }
  // The after-step hook (the driver hangs the observers' step() here: probes, work of loads, fault
  // checks, interrupts, checkpoints). May throw UnstableError or another exception to stop the
  // run; it propagates out of the integrator's advance_to.
  using AfterStep = std::function<void(long step, double t, const double* u, const double* v)>;
  void set_after_step(AfterStep f) { after_step_ = std::move(f); }
  // The velocities at t0: initial_velocity loads and the motion loads' v(t0).
  void apply_initial_velocity(double t0, double* v) const;
  // Sets the prescribed components of the motion loads' points to u(t), v(t); the kinetic energy
  // this gives them beyond what they had (a jump of a prescribed velocity at a history corner)
  // is work of those loads, added to impulse_work.
  void enforce_motion(double t);
  // Times in (0, end) the run must land a step on (the motion loads' history corners).
  std::vector<double> load_breakpoints() const;
  // Work the motion loads did through velocity jumps since the last call [J].
  double take_impulse_work() {
    const double w = impulse_work_;
    impulse_work_ = 0;
    return w;
  }
  // An evaluation an integrator made and then discarded (counted, then taken back).
  void uncount_evaluation() { --counters_.rhs_evaluations; }
  // The stepping's model time starts from zero (the set-up's evaluations are not the run's).
  void reset_model_time() { counters_.model_seconds = 0; }

  // --- a checkpoint's restore, and broken flags from outside ---
  // The System as a checkpoint saved it (state.hpp, SavedSystem): its state and broken flags,
  // the model set up again on them (RightHandSide::setup); then `restart` runs (the integrator's
  // init on the restored state: the evaluations it takes re-create what the saved run had, so
  // they are not counted); then the counters are the saved ones. Throws std::runtime_error where
  // the arrays' sizes are not this System's.
  void restore(const SavedSystem& saved, const std::function<void()>& restart = {});
  // Replaces the broken flags (one per directed bond of bonds(); twins must agree) and sets the
  // model up on them again; the damage field is recounted at its next use (a test's cut bonds).
  void set_broken(std::vector<uint8_t> broken);

  // --- MPI domain decomposition (decomposition.hpp, comm.hpp) ---
  // Over two or more ranks each rank's System holds its part of the body: the held points (its
  // owned rows [owned_begin(), owned_end()), the ghost rows within the bond search radius on
  // either side, and the whole body's anchor point, Points::anchor, appended last where it lies
  // outside them). points() (and n()), bonds(), state() and the loads' point lists are the held
  // points'; points().nx and ny, disc().lattice() and grid() are the whole body's. The ghosts'
  // families are empty, and directed bonds whose twin lies in a ghost's row have
  // twin = BondFamily::kNoTwin. The ghosts' displacements are their owners': acceleration and
  // break_and_accelerate, and break_bonds where fracture is on, first copy them in (exchange_halo;
  // the anchor's by broadcast from its owner). Their velocities are integrated from their own
  // bond-less accelerations (loads only) and are not their owners' (nothing reads them).
  // Quantities of the whole body are reductions over the owned points: the energies, the loads'
  // power, the spring energy and the impulse work as sums in the order one process takes them
  // (bit for bit), the counts as integer sums, the stable step as a minimum, the initiation time
  // as the earliest.
  const std::optional<Decomposition>& decomposition() const { return disc_.decomposition(); }
  bool decomposed() const { return disc_.decomposition().has_value(); }
  // The whole body's points and material (every rank holds them); on one process points().
  const Points& grid() const { return disc_.whole(); }
  size_t owned_begin() const { return disc_.owned().begin; }
  size_t owned_end() const { return disc_.owned().end; }
  // The ghosts' displacements (and the anchor's) in u from their owners' (all ranks at once).
  void exchange_halo(double* u);
  // The ghosts' values of a per-point array (data[comps i + c]) from their owners'.
  void exchange_points(double* data, size_t comps);
  // The loaded points of the whole body (global indices, sorted); on one process loaded_points().
  const std::vector<uint32_t>& grid_loaded_points() const { return decomposed() ? grid_load_points_ : load_points_; }
  // Global sums over ranks of the owned points' counts: points, directed bonds, pre-cut bonds,
  // bonds broken by fracture. On one process the local counts.
  size_t total_points() const;
  size_t total_directed_bonds() const;
  size_t total_precrack_bonds() const;
  size_t total_broken_directed() const;
  // The earliest initiation time of all ranks.
  std::optional<double> global_initiation_time() const;
  // The damage field of the whole body on rank 0, in grid order (empty on the other ranks);
  // damage() on one process.
  std::vector<double> grid_damage();

  // --- fields (computed on demand) ---
  // Damage per point, 1 - sum of intact wv / sum of all wv. Kept up to date from the rows that
  // lost bonds since the last call (BondFamily::row_broke); a recount of those rows, so bit for
  // bit what a full recount gives.
  const std::vector<double>& damage();
  void damage(std::vector<double>& D) { D = damage(); }
  void strain_energy_density(std::vector<double>& W) const;
  double kinetic_energy() const;
  double strain_energy() const;
  // Power of the loads at time t for velocities v [W]: force loads' b . v V, and the motion
  // loads' reactions (from the last evaluation) . v. Loads that store energy (springs) are not
  // counted: their work is spring_energy().
  double load_power(double t, const double* v) const;
  // The energy the loads that store it hold at the state's u [J]: sum of their energy density x
  // V over their points (springs: 1/2 k u^2 V).
  double spring_energy() const;

private:
  // Set-up (system.cpp, system_decomposed.cpp), in this order.
  void build_grid();
  void build_material();
  void decompose();
  void build_bonds();
  void cut_precracks();
  void mark_unbreakable();
  void setup_model();
  void build_loads();
  void map_loads_to_local();
  RightHandSide::SetupContext model_context();
  // After the broken flags changed from outside: the model is set up on them again, and the
  // damage field is recounted at its next use.
  void bonds_changed();

  double decomposed_load_power(double t, const double* v) const;
  double decomposed_spring_energy() const;
  void decomposed_impulse();
  // The view the per-point hooks of load L read (Load::PointView).
  Load::PointView view(const LoadSlot& L, const double* uu, const double* vv) const { return {L.idx, disc_.points_, uu, vv}; }
  void add_loads(double t, const double* u, double* a);
  // Counts the pass's broken bonds and sets initiation_time at the first one near a tip.
  void record_breaks(double t, size_t nb);
  size_t tip_rows_broken() const;  // broken bonds (pre-cracks included) in the rows of near_tip points
  // An evaluation that does not leave the strain energy of S.u() behind.
  void evaluation_without_energy() { energy_valid_ = false; }
  // The model's pass(es) for a at u, without loads: precompute then force, or the fused
  // break + force pass; returns directed bonds broken (0 when `breaking` is false).
  size_t model_evaluation(double t, const double* u, double* a, bool breaking);

  ExperimentConfig cfg_;
  Discretization disc_;
  ForceModel model_;
  State state_;
  Counters counters_;
  std::vector<LoadSlot> loads_;
  AfterStep after_step_;

  std::vector<uint32_t> load_points_;  // points under any load, sorted, once each
  std::vector<uint32_t> grid_load_points_;
  std::vector<double> impulse_terms_;   // decomposed: this step's impulse work of the owned points
  std::vector<uint64_t> load_owned_;    // decomposed: owned points of load L on rank r at [r * loads + L]
  mutable std::vector<double> power_terms_;
  size_t tip_broken_ = 0;              // tip_rows_broken() after the last pass, set-up or bonds_changed
  std::vector<double> v_half_;         // their v + kick0 a during verlet_step (2 per point)
  double impulse_work_ = 0;
  StateCheck state_check_ = StateCheck::unchecked;
  double energy_wanted_t_ = std::numeric_limits<double>::quiet_NaN();
  mutable std::vector<double> energy_W_;  // strain energy density of u(), when energy_valid_
  bool energy_valid_ = false;
  std::vector<double> damage_;
  size_t damage_broken_ = 0;  // broken_directed when damage_ was last brought up to date
};

}  // namespace pdlab
