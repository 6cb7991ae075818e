// The built-in observers (observer.hpp), one file each; make_observers (run.cpp) lists them.
#pragma once
#include <memory>

#include "pdlab/observer.hpp"

namespace pdlab {

std::unique_ptr<Observer> make_energy_observer();       // energy.cpp: work of loads, energy guard
std::unique_ptr<Observer> make_crack_observer();        // cracks.cpp: tips, lengths, speeds, paths
std::unique_ptr<Observer> make_probe_observer();        // probes.cpp: wave arrival
std::unique_ptr<Observer> make_state_guard();           // state_guard.cpp: NaN/Inf after each step
std::unique_ptr<Observer> make_interrupt_observer();    // interrupt.cpp: SIGINT, SIGTERM, requests
std::unique_ptr<Observer> make_checkpoint_observer();   // checkpointing.cpp: restart files
std::unique_ptr<Observer> make_progress_observer();     // progress.cpp: progress lines, callback
std::unique_ptr<Observer> make_history_observer();      // history.cpp: history.csv rows
std::unique_ptr<Observer> make_snapshot_observer();     // snapshots.cpp: fields.h5 / .xmf

// Over MPI ranks, the steps between the ranks' agreements on stopping (interrupt.cpp) and on
// writing a checkpoint (checkpointing.cpp): both happen at the same steps, so a stop request and
// a due checkpoint are seen together.
inline constexpr long kRankAgreementSteps = 64;

// JSON null for an empty optional, and back.
inline nlohmann::json json_or_null(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }
inline std::optional<double> opt_of(const nlohmann::json& j) {
  return j.is_null() ? std::nullopt : std::optional<double>(j.get<double>());
}

}  // namespace pdlab
