// The times a run stops at (every history sample, every snapshot, the end, the corners of
// prescribed motions), and the number of
// fixed steps velocity Verlet takes to visit them: `pdlab check` prints that count, and it is the
// `steps` of the run's summary.json.
#pragma once
#include <vector>

#include "pdlab/config.hpp"

namespace pdlab {

// History samples every output.history_interval (below the end), the snapshots, the end, and
// `extra` (the motion loads' history corners, System::load_breakpoints); sorted, and a time
// within 1e-9 dt of the one before it dropped.
std::vector<double> stop_times(const ExperimentConfig& cfg, double dt, const std::vector<double>& extra = {});

// Steps of velocity Verlet (models/integrator/velocity_verlet.cpp) from t = 0 through `stops`:
// step ends are base + n dt; a step whose end t1 >= t_stop - 1e-6 dt is shortened to land on
// t_stop, and the grid goes on from base only if |t1 - t_stop| <= 1e-6 dt, else it restarts at
// t_stop (base = t_stop, n = 0). Computed per stop, not step by step, in the same arithmetic.
long fixed_step_count(const std::vector<double>& stops, double dt);

}  // namespace pdlab
