// Run-cost estimates (estimate.hpp). The rate is measured here, not declared by the model: a short
// calibration of the experiment's right-hand side on a small plate of its own material, model and
// horizon, on one thread, once per right-hand side, its parameters and the horizon in a process.
#include "pdlab/estimate.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/system.hpp"
#include "pdlab/toml_writer.hpp"

namespace pdlab {
namespace {

// The OpenMP thread count, restored when the scope ends (a throw included).
struct ThreadCount {
  int before = omp_get_max_threads();
  explicit ThreadCount(int n) { omp_set_num_threads(n); }
  ~ThreadCount() { omp_set_num_threads(before); }
};

// The calibration plate: kCalibrationColumns x kCalibrationRows points at the experiment's dx and
// horizon (about 4600 points; 1.3e5 directed bonds at m = 4), no cracks, loads or no-fail boxes.
constexpr int kCalibrationColumns = 96, kCalibrationRows = 48;
// Timed passes: at least kMinPasses and kMinSeconds of them (after one untimed pass, in which the
// loops build their arrays).
constexpr int kMinPasses = 3;
constexpr double kMinSeconds = 0.02;

double calibrate(const ExperimentConfig& cfg) {
  ExperimentConfig c = cfg;
  const double dx = c.discretization.dx;
  c.geometry.length = kCalibrationColumns * dx;
  c.geometry.width = kCalibrationRows * dx;
  c.cracks.clear(), c.no_fail.clear(), c.loads.clear(), c.probes.clear();
  const ThreadCount one(1);
  System S(c);
  std::vector<double> a(2 * S.n(), 0.0);
  S.break_and_accelerate(0.0, S.u(), a.data());  // u = 0: nothing breaks, the arrays are built
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  double seconds = 0;
  long passes = 0;
  while (passes < kMinPasses || seconds < kMinSeconds) {
    S.break_and_accelerate(0.0, S.u(), a.data());
    ++passes;
    seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  return static_cast<double>(passes) * static_cast<double>(S.bonds().size()) / std::max(seconds, 1e-9);
}

}  // namespace

// Once per what sets the loops' cost: the right-hand side and its own parameters (precision,
// instruction set), the family size (horizon / dx, partial volumes) and whether bonds break; not
// the kernel, bond rule or material, which change constants, not work.
double measured_bond_rate(const ExperimentConfig& cfg) {
  static std::map<std::string, double> rates;
  const auto& d = cfg.discretization;
  std::string key = fmt::format("{}|{:.17g}|{}|{}|", cfg.model.rhs, d.horizon / d.dx, d.partial_volume, cfg.model.fracture);
  if (const toml::table* t = cfg.raw["model"][cfg.model.rhs].as_table()) key += to_toml(*t);
  const auto it = rates.find(key);
  if (it != rates.end()) return it->second;
  return rates[key] = calibrate(cfg);
}

double estimated_seconds(const ExperimentConfig& cfg, double bond_updates, int threads) {
  return bond_updates / (measured_bond_rate(cfg) * std::max(threads, 1));
}

}  // namespace pdlab
