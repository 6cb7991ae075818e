// Bond updates per second of the bond-based right-hand side on the paper's single-crack plate
// (experiments/rousseau_single.toml: dx = 0.5 mm, m = 4, ~1.5 million directed bonds), on 1 and 2
// threads, beside a plain reference loop (one directed bond per iteration, double precision,
// force only) kept here for comparison. A "bond update" is one directed bond i->j evaluated once.
// Run through `pdlab bench` (median of repetitions) or directly: bench/pdlab_bench.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <memory>
#include <random>

#include "pdlab/config.hpp"
#include "pdlab/system.hpp"

namespace {

pdlab::System& paper_plate() {
  static std::unique_ptr<pdlab::System> sys = [] {
    auto cfg = pdlab::load_experiment(std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml");
    auto s = std::make_unique<pdlab::System>(cfg);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> d(-1e-7, 1e-7);  // small random displacements [m]
    for (size_t k = 0; k < 2 * s->n(); ++k) s->u()[k] = d(rng);
    return s;
  }();
  return *sys;
}

void BM_rhs(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  auto& S = paper_plate();
  std::vector<double> a(2 * S.n());
  for (auto _ : st) {
    S.rhs_model->acceleration(S.u(), a.data());
    benchmark::DoNotOptimize(a.data());
  }
  st.counters["bond_updates_per_s"] = benchmark::Counter(static_cast<double>(S.bonds.size()) * st.iterations(),
                                                         benchmark::Counter::kIsRate);
  st.counters["threads"] = static_cast<double>(st.range(0));
}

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
  st.counters["bond_updates_per_s"] = benchmark::Counter(static_cast<double>(B.size()) * st.iterations(),
                                                         benchmark::Counter::kIsRate);
  st.counters["threads"] = static_cast<double>(st.range(0));
}

}  // namespace

BENCHMARK(BM_rhs)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_reference_loop)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
