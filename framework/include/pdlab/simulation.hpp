// The run driver: experiment -> System -> integrator -> observers -> writers.
// Observers read the state only at the times they asked for (snapshots, history samples);
// per step, only the cheap checks run (probes, work of loads, non-finite state).
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "pdlab/config.hpp"

namespace pdlab {

struct RunOptions {
  std::string out_dir;  // resolved output folder
  bool quiet = false;
  bool plots = true;    // call tools/plot_fields.py after the run (if output.plots)
  // Checkpoints (checkpoint.hpp): one every checkpoint_interval seconds of wall-clock time
  // (0: after every step; < 0: none, except the final one SIGINT/SIGTERM write).
  double checkpoint_interval = -1;
  bool resume = false;  // continue from the newest checkpoint in out_dir
};

// Exit codes of `pdlab run` (the contract; docs/experiment-format.md):
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   // I/O or internal failure
inline constexpr int kExitInput = 2;     // bad experiment file or arguments
inline constexpr int kExitUnstable = 3;  // NaN/Inf or energy blow-up
inline constexpr int kExitInterrupted = 130;  // SIGINT or SIGTERM: stopped cleanly, status "interrupted"

struct RunResult {
  int exit_code = kExitOk;
  nlohmann::json summary;
};

RunResult run_experiment(const ExperimentConfig& cfg, const RunOptions& opt);

}  // namespace pdlab
