// The run driver: experiment -> System -> integrator -> observers -> writers (run.cpp).
// Observers read the state only at the times they asked for (snapshots, history samples);
// per step, only the cheap checks run (probes, work of loads, non-finite state).
#pragma once
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdlab/config.hpp"

namespace pdlab {

class System;

// Where a run stands, for progress reports.
struct Progress {
  double t = 0, end = 0;  // simulated time and end time [s]
  long step = 0;
  double elapsed = 0;     // wall time since stepping began [s]
  double eta = 0;         // estimated wall time to the end [s]
};

struct RunOptions {
  // Output folder. Empty: nothing is written to disk (no folder, no summary.json), and the
  // results stay in memory (RunResult), as with keep_results.
  std::string out_dir;
  bool quiet = false;
  bool plots = true;    // call tools/plot_fields.py after the run (if output.plots)
  // Checkpoints (checkpoint.hpp): one every checkpoint_interval seconds of wall-clock time
  // (0: after every step; < 0: none, except the final one SIGINT/SIGTERM write). Over MPI ranks
  // the interval is looked at, and agreed, every 64 steps (0: every 64th step).
  double checkpoint_interval = -1;
  bool resume = false;  // continue from the newest checkpoint in out_dir
  // Keep history rows and snapshot fields in RunResult as well.
  bool keep_results = false;
  // Called every 1% of simulated time (and at the end), unless quiet; replaces the progress
  // lines on stderr when set.
  std::function<void(const Progress&)> progress;
  // Polled after every step (over MPI ranks: every 64th, the ranks agreeing); true stops the run
  // cleanly, as SIGINT does.
  std::function<bool()> stop_requested;
  // Called with the System as the run ended, before the summary (tests and diagnostics: the
  // bonds' state, the model's arrays).
  std::function<void(const System&)> on_finish;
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
  // With RunOptions::keep_results (or no out_dir):
  std::vector<std::string> history_columns;  // names, as in history.csv's header without units
  std::vector<std::string> history_units;
  std::vector<std::vector<double>> history;  // one row per sample; NaN where history.csv is empty
  std::vector<double> coordinates;           // x, y of each point [m], interleaved
  std::vector<double> spacing, area;         // each point's spacing h [m] (Points::spacing) and area [m^2]
  struct Snapshot {
    double time = 0;
    std::map<std::string, std::vector<double>> fields;  // as in fields.h5 (vectors: 3 per point)
  };
  std::vector<Snapshot> snapshots;
};

RunResult run_experiment(const ExperimentConfig& cfg, const RunOptions& opt);

}  // namespace pdlab
