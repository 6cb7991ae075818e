// What changes as a System runs (system.hpp): the state an integrator advances (displacements,
// velocities, the bonds' broken flags) with its owned and held views, and the run's counters.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "pdlab/discretization.hpp"

namespace pdlab {

// y = [u (2 held), v (2 held)], interleaved (x, y) per point, over the held points of the
// discretization (owned, ghosts, anchor: discretization.hpp), and the broken flags of their
// bonds. The integrator owns the stepping of u and v (it writes y, u(), v()); the broken flags
// change only through System's passes (break_bonds, break_and_accelerate, fused_verlet_step) and
// System::restore / System::set_broken. Views named _owned are the owned points' (what sums of the
// whole body add), views named _held every held point's (what a model's pass reads).
class State {
public:
  std::vector<double>& y() { return y_; }
  const std::vector<double>& y() const { return y_; }
  double* u() { return y_.data(); }
  double* v() { return y_.data() + 2 * held_; }
  const double* u() const { return y_.data(); }
  const double* v() const { return y_.data() + 2 * held_; }
  size_t held() const { return held_; }
  PointRange owned() const { return owned_; }
  std::span<const double> u_held() const { return {u(), 2 * held_}; }
  std::span<const double> v_held() const { return {v(), 2 * held_}; }
  std::span<const double> u_owned() const { return {u() + 2 * owned_.begin, 2 * owned_.size()}; }
  std::span<const double> v_owned() const { return {v() + 2 * owned_.begin, 2 * owned_.size()}; }
  // Per directed bond of the held points' families (BondFamily order; the ghosts' are empty):
  // 1 once broken, pre-cracks included.
  std::span<const uint8_t> broken() const { return {broken_->data(), broken_->size()}; }

private:
  friend class System;
  std::vector<double> y_;
  size_t held_ = 0;
  PointRange owned_;
  const std::vector<uint8_t>* broken_ = nullptr;  // Discretization::bonds().broken
};

// The run's counts on this rank (System::counters()); the whole body's are System's total_*.
struct Counters {
  long rhs_evaluations = 0;  // right-hand-side evaluations (acceleration, break_and_accelerate, fused steps)
  // Wall time spent inside acceleration, break_bonds, break_and_accelerate and fused_verlet_step
  // [s]: the model and the point updates folded into it. The rest of a run's stepping is the
  // framework's (loads' power, observers, samples, output). Two clock reads per call.
  double model_seconds = 0;
  double halo_seconds = 0;        // of model_seconds, the wall time in exchange_halo (decomposed runs) [s]
  size_t broken_directed = 0;     // directed bonds broken by fracture (not pre-cracks)
  std::optional<double> initiation_time;  // the first pass that broke a bond near a pre-crack tip [s]
};

// What a checkpoint holds of a System (System::restore): its state, broken flags and counters.
struct SavedSystem {
  std::vector<double> y;          // State::y()
  std::vector<uint8_t> broken;    // State::broken()
  long rhs_evaluations = 0;
  size_t broken_directed = 0;
  std::optional<double> initiation_time;
};

}  // namespace pdlab
