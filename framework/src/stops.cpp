// Stop times and velocity Verlet's step count (stops.hpp).
#include "pdlab/stops.hpp"

#include <algorithm>
#include <cmath>

namespace pdlab {

std::vector<double> stop_times(const ExperimentConfig& cfg, double dt, const std::vector<double>& extra) {
  const double end = cfg.time.end;
  std::vector<double> stops;
  const double hi = cfg.output.history_interval;
  for (long k = 1; k * hi < end * (1 - 1e-12); ++k) stops.push_back(k * hi);
  for (double t : cfg.output.snapshots) stops.push_back(t);
  stops.push_back(end);
  stops.insert(stops.end(), extra.begin(), extra.end());
  std::sort(stops.begin(), stops.end());
  std::vector<double> uniq;
  for (double t : stops)
    if (uniq.empty() || t - uniq.back() > 1e-9 * dt) uniq.push_back(t);
  return uniq;
}

long fixed_step_count(const std::vector<double>& stops, double dt) {
  double t = 0, base = 0;
  long n = 0;  // steps since base
  long steps = 0;
  // The step end base + k dt, in the integrator's arithmetic; it grows with k.
  auto end_of = [&](long k) { return base + static_cast<double>(k) * dt; };
  for (const double t_stop : stops) {
    if (!(t < t_stop)) continue;
    const double land = t_stop - 1e-6 * dt;
    // The first k > n whose step end reaches `land`: the step that lands on t_stop. A guess from
    // the division, then corrected in the integrator's own arithmetic (end_of is monotone in k).
    long k = std::max(n + 1, static_cast<long>(std::ceil((land - base) / dt)));
    while (k > n + 1 && end_of(k - 1) >= land) --k;
    while (end_of(k) < land) ++k;
    steps += k - n;
    if (std::abs(end_of(k) - t_stop) <= 1e-6 * dt) {
      n = k;
    } else {
      base = t_stop;
      n = 0;
    }
    t = t_stop;
  }
  return steps;
}

}  // namespace pdlab
