// Bond updates per second of the bond-based right-hand side on the paper's single-crack plate
// (experiments/rousseau_single.toml: dx = 0.5 mm, m = 4, ~1.5 million directed bonds), on 1 and 2
// threads. A "bond update" is one directed bond i->j evaluated once.
//   BM_rhs            acceleration(), the default precision (mixed: float per bond, sums in
//                     double, the widest SIMD loop this CPU has; models/rhs/bond_kernels.hpp)
//   BM_rhs_double     acceleration() with [model.bond_based] precision = "double"
//   BM_rhs_avx2, BM_rhs_scalar   the mixed loops forced to a narrower instruction set
//   BM_fused          break_and_accelerate() (velocity Verlet's pass: break test + force), mixed
//   BM_fused_double   the same in double
//   BM_reference_loop a plain loop (one directed bond per iteration, double, force only), kept
//                     here for comparison
//   BM_run            a short run: 250 velocity-Verlet steps from rest under the impact load
//                     (before any bond breaks), System and integrator only, no observers/output
// Run through `pdlab bench` (median of repetitions) or directly: bench/pdlab_bench.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <string>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/system.hpp"

namespace {

// The plate, once per set of overrides, with small random displacements.
pdlab::System& paper_plate(const std::string& overrides = "") {
  static std::map<std::string, std::unique_ptr<pdlab::System>> plates;
  auto& sys = plates[overrides];
  if (!sys) {
    std::vector<std::string> ov;
    if (!overrides.empty()) ov.push_back(overrides);
    auto cfg = pdlab::load_experiment(std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml", ov);
    sys = std::make_unique<pdlab::System>(cfg);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> d(-1e-7, 1e-7);  // small random displacements [m]
    for (size_t k = 0; k < 2 * sys->n(); ++k) sys->u()[k] = d(rng);
  }
  return *sys;
}

void count(benchmark::State& st, double bonds_per_iteration) {
  st.counters["bond_updates_per_s"] = benchmark::Counter(bonds_per_iteration * st.iterations(),
                                                         benchmark::Counter::kIsRate);
  st.counters["threads"] = static_cast<double>(st.range(0));
}

// The plate for `overrides`, or nullptr (and the benchmark skipped) where this CPU cannot run it.
pdlab::System* plate_or_skip(benchmark::State& st, const std::string& overrides) {
  try {
    return &paper_plate(overrides);
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
    return nullptr;
  }
}

void rhs(benchmark::State& st, const std::string& overrides) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System* plate = plate_or_skip(st, overrides);
  if (!plate) return;
  pdlab::System& S = *plate;
  std::vector<double> a(2 * S.n());
  S.rhs_model->acceleration(S.u(), a.data());  // the mixed loops build their arrays on first use
  for (auto _ : st) {
    S.rhs_model->acceleration(S.u(), a.data());
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(S.bonds.size()));
}

void fused(benchmark::State& st, const std::string& overrides) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System* plate = plate_or_skip(st, overrides);
  if (!plate) return;
  pdlab::System& S = *plate;
  std::vector<double> a(2 * S.n());
  bool tip = false;
  for (auto _ : st) {
    const size_t nb = S.rhs_model->break_and_accelerate(S.u(), a.data(), S.near_tip, &tip);
    benchmark::DoNotOptimize(nb);
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(S.bonds.size()));
}

void BM_rhs(benchmark::State& st) { rhs(st, ""); }
void BM_rhs_double(benchmark::State& st) { rhs(st, "model.bond_based.precision=\"double\""); }
void BM_rhs_avx2(benchmark::State& st) { rhs(st, "model.bond_based.simd=\"avx2\""); }
void BM_rhs_scalar(benchmark::State& st) { rhs(st, "model.bond_based.simd=\"scalar\""); }
void BM_fused(benchmark::State& st) { fused(st, ""); }
void BM_fused_double(benchmark::State& st) { fused(st, "model.bond_based.precision=\"double\""); }

// The plain loop: the textbook form, branch on the broken flag, divide for the stretch.
void BM_reference_loop(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  auto& S = paper_plate();
  const auto& B = S.bonds;
  const auto& P = S.points;
  std::vector<double> a(2 * S.n());
  const double* u = S.u();
  for (auto _ : st) {
#pragma omp parallel for schedule(static)
    for (long i = 0; i < static_cast<long>(P.n); ++i) {
      double fx = 0, fy = 0;
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        if (B.broken[k]) continue;
        const uint32_t j = B.nbr[k];
        const double ex = P.x[j] + u[2 * j] - P.x[i] - u[2 * i];
        const double ey = P.y[j] + u[2 * j + 1] - P.y[i] - u[2 * i + 1];
        const double r = std::sqrt(ex * ex + ey * ey);
        const double s = (r - B.len[k]) / B.len[k];
        const double f = B.cv[k] * s / r;
        fx += f * ex;
        fy += f * ey;
      }
      a[2 * i] = fx / P.rho[i];
      a[2 * i + 1] = fy / P.rho[i];
    }
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(B.size()));
}

// 250 steps (10 us of the experiment) from rest: velocity Verlet's vector updates, the fused
// break-and-force pass and the loads, as in `pdlab run` less its observers and output.
void BM_run(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  static std::unique_ptr<pdlab::System> sys;
  if (!sys) {
    sys = std::make_unique<pdlab::System>(
        pdlab::load_experiment(std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml"));
  }
  pdlab::System& S = *sys;
  const auto* vv = pdlab::Registry<pdlab::Integrator>::instance().find("velocity_verlet");
  const double dt = S.config().time.dt.value_or(0.04e-6);  // the experiment gives dt = 0.04 us
  constexpr long kSteps = 250;
  long steps = 0;
  for (auto _ : st) {
    st.PauseTiming();
    std::fill(S.state.begin(), S.state.end(), 0.0);
    auto integ = vv->make(pdlab::default_params(vv->params));
    st.ResumeTiming();
    integ->init(S, 0.0, dt);
    integ->advance_to(kSteps * dt);
    steps += integ->steps();
    benchmark::DoNotOptimize(S.state.data());
  }
  st.counters["bond_updates_per_s"] =
      benchmark::Counter(static_cast<double>(S.bonds.size()) * static_cast<double>(steps), benchmark::Counter::kIsRate);
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  st.counters["threads"] = static_cast<double>(st.range(0));
}

}  // namespace

BENCHMARK(BM_rhs)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rhs_double)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rhs_avx2)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rhs_scalar)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_fused)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_fused_double)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_reference_loop)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_run)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
