// Bond updates per second of the bond-based right-hand side on the paper's single-crack plate
// (experiments/rousseau_single.toml: dx = 0.5 mm, m = 4, 22496 points, 1.48 million directed
// bonds), on 1 and 2 threads. A "bond update" is one directed bond i->j evaluated once.
//   BM_fused          break_and_accelerate(): velocity Verlet's pass (break test + force) in the
//                     default precision (mixed: float per bond, sums in double, the widest SIMD
//                     loop this CPU has; models/rhs/bond_kernels.hpp). This is "the RHS alone".
//   BM_rhs            acceleration() alone (no break test), mixed
//   BM_rhs_avx2, BM_rhs_scalar   the mixed loops forced to a narrower instruction set
//   BM_fused_double   break_and_accelerate() with [model.bond_based] precision = "double"
//   BM_energy         strain_energy_density(), mixed (what each history sample costs)
//   BM_verlet_step    one whole velocity-Verlet step (System::fused_verlet_step): kick and drift, break +
//                     force, kick, with the point updates folded into the fused pass
//   BM_register_limit the grouped AVX-512 loop's instructions on register data: its arithmetic limit
//   BM_plain_fused    the plain fused scalar loop (force and break test in one pass,
//                     float bond constants, double positions, CSR order), kept for comparison
//   BM_reference_loop the textbook double loop (branch on broken, divide for the stretch)
//   BM_whole_run      (runs first) `pdlab run experiments/rousseau_single.toml` as a child process, asking for
//                     summary.json only (no snapshots, no plots): process wall time, the stepping
//                     time summary.json reports, the child's peak memory (wait4 ru_maxrss), and
//                     the framework's share measured in the run (1 - model_time_s / wall_time_s:
//                     the stepping outside the model's calls), and after each run the cost of the
//                     point updates folded into a step (step / fused pass - 1, interleaved with the
//                     same step done in turn); medians over the repetitions
// The state-based right-hand side (rhs = "state_based", models/rhs/state_based.cpp: two passes,
// dilatation then force) on the same plate, beside the bond-based one in the same run:
//   BM_sb_fused       break_and_accelerate(): the dilatation pass with the break test, then the
//                     force pass (what each velocity-Verlet step costs the model), mixed, widest SIMD
//   BM_sb_rhs         precompute() + acceleration(): one evaluation without breaking (ARKODE stages)
//   BM_sb_fused_avx2, BM_sb_fused_scalar   the same loops forced to a narrower instruction set
//   BM_sb_fused_double  with [model.state_based] precision = "double"
//   BM_sb_energy      strain_energy_density() (double)
//   BM_sb_whole_run   `pdlab run experiments/rousseau_single.toml --set model.rhs="state_based"`
// ARKODE (models/integrator/arkode.cpp) against velocity Verlet on the same plate:
//   BM_arkode_whole_run  `pdlab run experiments/rousseau_single.toml` with velocity Verlet and then with
//                     ARKODE's Bogacki-Shampine 4(2)3 at the same fixed dt, back to back in each
//                     repetition: each run's stepping and model time (summary.json), ARKODE's share
//                     of its stepping outside the model's calls, and its stepping against its
//                     right-hand sides x velocity Verlet's model time per step
//   BM_arkode_vector_ops the vector operations ERKStep takes per Bogacki-Shampine step at a fixed
//                     step (arkode_vector.hpp; listed at vector_step below) on vectors of the plate's
//                     4 n entries: bytes named by the operations per second
//   BM_stream_triad   a[i] = b[i] + s c[i] over ten vectors of 4 n entries in turn (the working set
//                     ERKStep's vectors span): the bandwidth this machine gives those operations
// In a build with MPI:
//   BM_mpi_one_rank   the whole run plainly and under `mpirun -np 1`, back to back: the ratio of their
//                     stepping rates (what the MPI layer costs a run on one rank)
// `pdlab bench` runs this with --benchmark_repetitions (default 5) and this program then prints a
// summary of the medians: rates per thread count, ratios against the plain loops, the framework's
// share of a run, peak memory and bytes per bond.
#include <benchmark/benchmark.h>
#include <immintrin.h>
#include <omp.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <stdexcept>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/system.hpp"
#include "integrator/arkode_vector.hpp"

namespace {

const std::string kExperiment = std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml";

// The plate, once per set of overrides, with small random displacements.
pdlab::System& paper_plate(const std::string& overrides = "") {
  static std::map<std::string, std::unique_ptr<pdlab::System>> plates;
  auto& sys = plates[overrides];
  if (!sys) {
    std::vector<std::string> ov;  // one override per line
    for (size_t a = 0; a < overrides.size();) {
      const size_t b = std::min(overrides.find('\n', a), overrides.size());
      ov.push_back(overrides.substr(a, b - a));
      a = b + 1;
    }
    sys = std::make_unique<pdlab::System>(pdlab::load_experiment(kExperiment, ov));
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> d(-1e-7, 1e-7);  // small random displacements [m]
    for (size_t k = 0; k < 2 * sys->n(); ++k) sys->u()[k] = d(rng);
  }
  return *sys;
}

void count(benchmark::State& st, double bonds_per_iteration) {
  st.counters["bond_updates_per_s"] = benchmark::Counter(bonds_per_iteration * static_cast<double>(st.iterations()),
                                                         benchmark::Counter::kIsRate);
  st.counters["bonds"] = bonds_per_iteration;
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
  S.model().rhs().acceleration(S.u(), a.data());  // the mixed loops build their arrays on first use
  for (auto _ : st) {
    S.model().rhs().acceleration(S.u(), a.data());
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(S.bonds().size()));
}

void fused(benchmark::State& st, const std::string& overrides) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System* plate = plate_or_skip(st, overrides);
  if (!plate) return;
  pdlab::System& S = *plate;
  std::vector<double> a(2 * S.n());
  S.model().rhs().break_and_accelerate(S.u(), a.data());
  for (auto _ : st) {
    const size_t nb = S.model().rhs().break_and_accelerate(S.u(), a.data());
    benchmark::DoNotOptimize(nb);
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(S.bonds().size()));
}

void BM_fused(benchmark::State& st) { fused(st, ""); }
void BM_rhs(benchmark::State& st) { rhs(st, ""); }
void BM_rhs_avx2(benchmark::State& st) { rhs(st, "model.bond_based.simd=\"avx2\""); }
void BM_rhs_scalar(benchmark::State& st) { rhs(st, "model.bond_based.simd=\"scalar\""); }
void BM_fused_double(benchmark::State& st) { fused(st, "model.bond_based.precision=\"double\""); }

const std::string kStateBased = "model.rhs=\"state_based\"";
void BM_sb_fused(benchmark::State& st) { fused(st, kStateBased); }
void BM_sb_fused_avx2(benchmark::State& st) { fused(st, kStateBased + "\nmodel.state_based.simd=\"avx2\""); }
void BM_sb_fused_scalar(benchmark::State& st) { fused(st, kStateBased + "\nmodel.state_based.simd=\"scalar\""); }
void BM_sb_fused_double(benchmark::State& st) { fused(st, kStateBased + "\nmodel.state_based.precision=\"double\""); }

// One evaluation as the System makes it for a model with a precompute pass (ARKODE's stages).
void BM_sb_rhs(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System* plate = plate_or_skip(st, kStateBased);
  if (!plate) return;
  pdlab::System& S = *plate;
  std::vector<double> a(2 * S.n());
  S.model().rhs().precompute(S.u());
  S.model().rhs().acceleration(S.u(), a.data());
  for (auto _ : st) {
    S.model().rhs().precompute(S.u());
    S.model().rhs().acceleration(S.u(), a.data());
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(S.bonds().size()));
}

void BM_sb_energy(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System& S = paper_plate(kStateBased);
  std::vector<double> W(S.n());
  S.model().rhs().strain_energy_density(S.u(), W.data());
  for (auto _ : st) {
    S.model().rhs().strain_energy_density(S.u(), W.data());
    benchmark::DoNotOptimize(W.data());
  }
  count(st, static_cast<double>(S.bonds().size()));
}

void BM_energy(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System& S = paper_plate();
  std::vector<double> W;
  S.strain_energy_density(W);
  for (auto _ : st) {
    S.strain_energy_density(W);
    benchmark::DoNotOptimize(W.data());
  }
  count(st, static_cast<double>(S.bonds().size()));
}

// One whole velocity-Verlet step as a run takes it (System::fused_verlet_step: kick and drift folded
// into the pass that makes the float copy of u, break + force, the closing kick where each row's
// acceleration is written, the loaded points' kick redone), with zero step sizes so that the state
// stays as it is between repetitions.
void BM_verlet_step(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  pdlab::System& S = paper_plate();
  std::vector<double> a(2 * S.n(), 0.0);
  S.fused_verlet_step(0.0, 0.0, 0.0, 0.0, a.data());
  for (auto _ : st) {
    S.fused_verlet_step(0.0, 0.0, 0.0, 0.0, a.data());
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(S.bonds().size()));
}

// The arithmetic limit of the grouped AVX-512 loop: its instruction sequence per 16 bonds
// (models/rhs/bond_kernels.cpp, group_avx512: stretch, break compare and mask, sqrt, divide,
// force, float->double accumulation) on register data, 8 independent rows, no loads. The kernel's
// rate divided by this one says how close it runs to the core's arithmetic throughput.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"  // GCC 12's intrinsic headers (bond_kernels.cpp)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
__attribute__((target("avx2,fma,avx512f"), noinline)) double register_limit(long n) {
  __m512 ux[8];
  __m512d sx[8], sy[8];
  for (int k = 0; k < 8; ++k) ux[k] = _mm512_set1_ps(1e-6f * static_cast<float>(k + 1)), sx[k] = sy[k] = _mm512_setzero_pd();
  const __m512 xx = _mm512_set1_ps(5e-4f), xy = _mm512_set1_ps(2e-4f), len = _mm512_set1_ps(5.4e-4f);
  const __m512 len2 = _mm512_set1_ps(2.9e-7f), kf = _mm512_set1_ps(1e15f), thr = _mm512_set1_ps(1e-9f);
  for (long i = 0; i < n; ++i)
    for (int k = 0; k < 8; ++k) {
      const __m512 etx = _mm512_sub_ps(ux[k], xy), ety = _mm512_sub_ps(ux[k], xx);
      const __m512 ex = _mm512_add_ps(xx, etx), ey = _mm512_add_ps(xy, ety);
      const __m512 d = _mm512_fmadd_ps(etx, _mm512_add_ps(ex, xx), _mm512_mul_ps(ety, _mm512_add_ps(ey, xy)));
      const __mmask16 brk = _mm512_cmp_ps_mask(d, thr, _CMP_GT_OQ);
      // the kernel's clamps (coincident points): |e|^2 >= 0, denominator >= |xi|^2 2^-40
      const __m512 r2 = _mm512_max_ps(_mm512_add_ps(len2, d), _mm512_setzero_ps()), r = _mm512_sqrt_ps(r2);
      const __m512 den = _mm512_max_ps(_mm512_fmadd_ps(len, r, r2), _mm512_mul_ps(len2, _mm512_set1_ps(0x1p-40f)));
      const __m512 f = _mm512_maskz_mul_ps(static_cast<__mmask16>(~brk), kf, _mm512_div_ps(d, den));
      const __m512 fx = _mm512_mul_ps(f, ex), fy = _mm512_mul_ps(f, ey);
      sx[k] = _mm512_add_pd(sx[k], _mm512_cvtps_pd(_mm512_castps512_ps256(fx)));
      sx[k] = _mm512_add_pd(sx[k], _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(fx), 1))));
      sy[k] = _mm512_add_pd(sy[k], _mm512_cvtps_pd(_mm512_castps512_ps256(fy)));
      sy[k] = _mm512_add_pd(sy[k], _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(fy), 1))));
      ux[k] = _mm512_add_ps(ux[k], _mm512_set1_ps(1e-12f));
      __asm__ volatile("" : "+v"(ux[k]), "+v"(sx[k]), "+v"(sy[k]));  // no hoisting, no folding
    }
  double out = 0;
  for (int k = 0; k < 8; ++k) out += _mm512_reduce_add_pd(sx[k]) + _mm512_reduce_add_pd(sy[k]);
  return out;
}
#pragma GCC diagnostic pop

void BM_register_limit(benchmark::State& st) {
  __builtin_cpu_init();
  if (!__builtin_cpu_supports("avx512f")) {
    st.SkipWithError("no AVX-512 on this CPU");
    return;
  }
  constexpr long kIter = 10000;  // x 8 rows x 16 lanes bonds
  for (auto _ : st) benchmark::DoNotOptimize(register_limit(kIter));
  count(st, static_cast<double>(kIter * 8 * 16));
}

// The plain fused loop: one directed bond per iteration, force and break test in one pass,
// float bond constants (kf, rc2), double positions and displacements.
void BM_plain_fused(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  auto& S = paper_plate();
  const auto& B = S.bonds();
  const auto& P = S.points();
  const std::vector<double>& kfd = *S.model().rhs().bond_array("force_constant");
  const std::vector<double>& rc2d = *S.model().rhs().bond_array("break_radius_squared");
  std::vector<float> kf(kfd.begin(), kfd.end()), rc2(B.size()), len(B.len.begin(), B.len.end());
  for (size_t k = 0; k < B.size(); ++k)
    rc2[k] = std::isfinite(rc2d[k]) ? static_cast<float>(rc2d[k]) : std::numeric_limits<float>::max();
  std::vector<uint8_t> broken = B.broken;
  std::vector<double> a(2 * S.n());
  const double* u = S.u();
  for (auto _ : st) {
    long nb = 0;
#pragma omp parallel for schedule(static) reduction(+ : nb)
    for (long i = 0; i < static_cast<long>(P.n); ++i) {
      double fx = 0, fy = 0;
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        const uint32_t j = B.nbr[k];
        const double ex = P.x[j] - P.x[i] + u[2 * j] - u[2 * i];
        const double ey = P.y[j] - P.y[i] + u[2 * j + 1] - u[2 * i + 1];
        const double r2 = ex * ex + ey * ey;
        if (r2 > rc2[k] && !broken[k]) broken[k] = 1, kf[k] = 0, ++nb;
        const double f = kf[k] * (1.0 - len[k] / std::sqrt(r2));
        fx += f * ex;
        fy += f * ey;
      }
      a[2 * i] = fx / P.rho[i];
      a[2 * i + 1] = fy / P.rho[i];
    }
    benchmark::DoNotOptimize(nb);
    benchmark::DoNotOptimize(a.data());
  }
  count(st, static_cast<double>(B.size()));
}

// The textbook loop: branch on the broken flag, divide for the stretch, all double.
void BM_reference_loop(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  auto& S = paper_plate();
  const auto& B = S.bonds();
  const auto& P = S.points();
  const std::vector<double>& cv = *S.model().rhs().bond_array("micromodulus_volume");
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
        const double f = cv[k] * s / r;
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

// `pdlab run` of the paper case with only summary.json asked for, as a child process: its wall
// time, CPU time (wait4) and peak memory; `sets` are extra --set overrides.
struct ChildRun {
  double wall = 0, cpu = 0, maxrss = 0;
  nlohmann::json summary;
};
// launcher: a command the run starts under (e.g. mpirun -np 1), empty for the plain process.
ChildRun run_child(int threads, const std::string& out, const std::vector<std::string>& sets,
                   const std::vector<std::string>& launcher = {}) {
  const std::string t = std::to_string(threads);
  std::vector<std::string> args = launcher;
  for (std::string a : {std::string(PDLAB_EXE), std::string("run"), std::string(kExperiment), std::string("-o"), out,
                        std::string("-t"), t, std::string("-q"), std::string("--no-plots"), std::string("--set"),
                        std::string("output.snapshots=[]")})
    args.push_back(std::move(a));
  for (const auto& x : sets) args.push_back("--set"), args.push_back(x);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    if (FILE* null = std::freopen("/dev/null", "w", stdout)) (void)null;
    execvp(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  ChildRun r;
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("pdlab run failed");
  r.cpu = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  r.maxrss = static_cast<double>(ru.ru_maxrss) * 1024.0;  // KiB on Linux
  std::ifstream f(out + "/summary.json");
  r.summary = nlohmann::json::parse(f);
  return r;
}

// The cost of velocity Verlet's point updates (kick, drift, kick, loaded points) folded into a
// fused pass: one whole step (BM_verlet_step) against one fused pass (break + force, mixed: the
// RHS alone) on the paper plate, timed in interleaved triples with the same step done in turn
// (the two vector loops around System::break_and_accelerate, as before the fold), so that all
// three see the same machine load; medians over 41 triples of step / pass - 1.
struct PointUpdates {
  double folded = 0, in_turn = 0;
};
PointUpdates point_update_share(int threads) {
  omp_set_num_threads(threads);
  pdlab::System& S = paper_plate();
  const long m = static_cast<long>(2 * S.n());
  std::vector<double> a(2 * S.n(), 0.0), folded, in_turn;
  double* u = S.u();
  double* v = S.v();
  const double half = 0.0, h = 0.0;  // zero steps: the state does not drift between repetitions
  using C = std::chrono::steady_clock;
  const auto sec = [](C::time_point x, C::time_point y) { return std::chrono::duration<double>(y - x).count(); };
  for (int k = 0; k < 42; ++k) {
    const auto t0 = C::now();
    benchmark::DoNotOptimize(S.model().rhs().break_and_accelerate(S.u(), a.data()));
    const auto t1 = C::now();
    S.fused_verlet_step(0.0, 0.0, 0.0, 0.0, a.data());
    const auto t2 = C::now();
#pragma omp parallel for schedule(static)
    for (long q = 0; q < m; ++q) {
      v[q] += half * a[q];
      u[q] += h * v[q];
    }
    S.break_and_accelerate(0.0, u, a.data());
#pragma omp parallel for schedule(static)
    for (long q = 0; q < m; ++q) v[q] += half * a[q];
    const auto t3 = C::now();
    if (k > 0) folded.push_back(sec(t1, t2) / sec(t0, t1) - 1.0), in_turn.push_back(sec(t2, t3) / sec(t0, t1) - 1.0);
  }
  std::sort(folded.begin(), folded.end());
  std::sort(in_turn.begin(), in_turn.end());
  return {folded[folded.size() / 2], in_turn[in_turn.size() / 2]};
}

// After a benchmark's child runs: their output folder removed; the iterations to average over.
double child_runs_done(const benchmark::State& st, const std::string& out) {
  std::filesystem::remove_all(out);
  return static_cast<double>(std::max<benchmark::IterationCount>(st.iterations(), 1));
}

// The whole run, repeated; each repetition also times the fused pass right after it (above).
void BM_whole_run(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const std::string out = "/tmp/pdlab_bench_run_" + std::to_string(getpid());
  double wall = 0, stepping = 0, setup = 0, maxrss = 0, evals = 0, bonds = 0, cpu = 0;
  try {
    std::vector<double> shares, updates, updates_in_turn;
    for (auto _ : st) {
      const ChildRun r = run_child(threads, out, {});
      st.SetIterationTime(r.wall);
      const auto& s = r.summary;
      // The framework's share of this run, measured in the run itself: the stepping time outside
      // the model's calls (summary.json's model_time_s). The first run's peak memory is the one
      // reported: once the plate exists in this process a forked child counts it as its own.
      shares.push_back(1.0 - s["model_time_s"].get<double>() / s["wall_time_s"].get<double>());
      const PointUpdates pu = point_update_share(threads);
      updates.push_back(pu.folded);
      updates_in_turn.push_back(pu.in_turn);
      wall += r.wall;
      cpu += r.cpu;
      stepping += s["wall_time_s"].get<double>();
      setup += s["setup_time_s"].get<double>();
      evals += s["rhs_evaluations"].get<double>();
      bonds = s["directed_bonds"].get<double>();
      if (maxrss == 0) maxrss = r.maxrss;
    }
    std::sort(shares.begin(), shares.end());
    std::sort(updates.begin(), updates.end());
    std::sort(updates_in_turn.begin(), updates_in_turn.end());
    if (!shares.empty()) st.counters["framework_share"] = shares[shares.size() / 2];
    if (!updates.empty()) st.counters["point_update_share"] = updates[updates.size() / 2];
    if (!updates_in_turn.empty()) st.counters["point_update_share_in_turn"] = updates_in_turn[updates_in_turn.size() / 2];
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
  }
  const double n = child_runs_done(st, out);
  st.counters["process_wall_s"] = wall / n;
  st.counters["process_cpu_s"] = cpu / n;
  st.counters["stepping_s"] = stepping / n;
  st.counters["setup_s"] = setup / n;
  st.counters["rhs_evaluations"] = evals / n;
  st.counters["bond_updates_per_s"] = stepping > 0 ? evals * bonds / stepping : 0.0;
  st.counters["bonds"] = bonds;
  st.counters["peak_rss_bytes"] = maxrss;
}

// The paper's run with the state-based model: process wall time, stepping time and rate.
void BM_sb_whole_run(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const std::string out = "/tmp/pdlab_bench_sb_run_" + std::to_string(getpid());
  double wall = 0, stepping = 0, setup = 0, model = 0, evals = 0, bonds = 0;
  try {
    for (auto _ : st) {
      const ChildRun r = run_child(threads, out, {kStateBased});
      st.SetIterationTime(r.wall);
      const auto& s = r.summary;
      wall += r.wall;
      stepping += s["wall_time_s"].get<double>();
      setup += s["setup_time_s"].get<double>();
      model += s["model_time_s"].get<double>();
      evals += s["rhs_evaluations"].get<double>();
      bonds = s["directed_bonds"].get<double>();
    }
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
  }
  const double n = child_runs_done(st, out);
  st.counters["process_wall_s"] = wall / n;
  st.counters["stepping_s"] = stepping / n;
  st.counters["setup_s"] = setup / n;
  st.counters["model_s"] = model / n;
  st.counters["bond_updates_per_s"] = stepping > 0 ? evals * bonds / stepping : 0.0;
  st.counters["bonds"] = bonds;
}

// Velocity Verlet and ARKODE's Bogacki-Shampine 4(2)3 at the same fixed dt on the paper's run,
// back to back in each repetition so that both see the same machine load.
void BM_arkode_whole_run(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const std::string out = "/tmp/pdlab_bench_arkode_" + std::to_string(getpid());
  std::vector<double> vv_step, vv_model, ark_step, ark_model, share, target, over_vv;
  double rhs = 0, vv_steps = 0;
  try {
    for (auto _ : st) {
      const ChildRun v = run_child(threads, out, {});
      const ChildRun a = run_child(threads, out, {"time.integrator=\"arkode\"",
                                                  "time.arkode.method=\"ARKODE_BOGACKI_SHAMPINE_4_2_3\""});
      st.SetIterationTime(v.wall + a.wall);
      const auto& sv = v.summary;
      const auto& sa = a.summary;
      vv_step.push_back(sv["wall_time_s"].get<double>()), vv_model.push_back(sv["model_time_s"].get<double>());
      ark_step.push_back(sa["wall_time_s"].get<double>()), ark_model.push_back(sa["model_time_s"].get<double>());
      vv_steps = sv["steps"].get<double>(), rhs = sa["rhs_evaluations"].get<double>();
      share.push_back(1.0 - ark_model.back() / ark_step.back());
      // The target: ARKODE's stepping at most 1.25 x its right-hand sides x velocity Verlet's
      // model time per step (a velocity-Verlet step is one fused right-hand side).
      target.push_back(ark_step.back() / (rhs * vv_model.back() / vv_steps));
      over_vv.push_back(ark_step.back() / vv_step.back());
    }
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
  }
  child_runs_done(st, out);
  const auto median = [](std::vector<double> x) {
    if (x.empty()) return 0.0;
    std::sort(x.begin(), x.end());
    return x[x.size() / 2];
  };
  st.counters["vv_stepping_s"] = median(vv_step);
  st.counters["vv_model_s"] = median(vv_model);
  st.counters["arkode_stepping_s"] = median(ark_step);
  st.counters["arkode_model_s"] = median(ark_model);
  st.counters["arkode_outside_share"] = median(share);
  st.counters["arkode_over_rhs_target"] = median(target);
  st.counters["arkode_over_vv"] = median(over_vv);
  st.counters["arkode_rhs"] = rhs;
  st.counters["vv_steps"] = vv_steps;
}

// ERKStep's vector operations of one Bogacki-Shampine step at a fixed step (SUNDIALS 6.4,
// arkode.c / arkode_erkstep.c, with arkode.cpp's settings), on vectors of n entries, and the bytes
// they name (8 per entry read or written):
//   ARKODE's check of the tolerances (a norm of y_n against the constant weights arkode.cpp
//   writes once), stages 2..4: y = y_n + h sum a_ij F_j (2, 3, 4 vectors in) with the stage copy
//   writing v into f's first half from the block in L1 (half a vector written), the solution
//   y_n + h sum b_j F_j (5 vectors in), the dense output's copy of y, f(t_n+1) into ARKODE's own
//   f, y into y_n, and f(t_n+1) itself: v and the acceleration the hook's fused pass kept
//   (arkode.cpp), half a vector each, in one region. The solution's sum checks y for NaN and Inf
//   on the way (the run's fault check then scans nothing). Parallel regions per step: 9 (the
//   model's passes add theirs in a run).
struct VectorStep {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr, yn = nullptr, ewt = nullptr, hist = nullptr, fn = nullptr, kept = nullptr;
  N_Vector F[4] = {};
  pdlab::arkode_ops::StageCopy copy;
  explicit VectorStep(size_t n) {
    SUNContext_Create(nullptr, &ctx);
    y = N_VNew_Serial(static_cast<sunindextype>(n), ctx);
    pdlab::arkode_ops::install(y, false, false);  // a fixed step
    N_Vector* all[] = {&yn, &ewt, &hist, &fn, &kept, &F[0], &F[1], &F[2], &F[3]};
    for (N_Vector* v : all) *v = N_VClone(y);
    for (N_Vector v : {y, yn, ewt, hist, fn, kept, F[0], F[1], F[2], F[3]}) N_VConst(1e-3, v);
    N_VConst(1e-300, ewt);
    copy.y = N_VGetArrayPointer(y), copy.length = static_cast<sunindextype>(n), copy.stages = 4;
  }
  ~VectorStep() {
    for (N_Vector v : {y, yn, ewt, hist, fn, kept, F[0], F[1], F[2], F[3]}) N_VDestroy(v);
    SUNContext_Free(&ctx);
  }
  // One step; returns the bytes its operations name.
  double step(double h) {
    const pdlab::arkode_ops::StageCopyScope scope(copy);
    const size_t n = static_cast<size_t>(N_VGetLength(y)), half = n / 2;
    double* Y = N_VGetArrayPointer(y);
    double c[5];
    N_Vector X[5];
    benchmark::DoNotOptimize(N_VWrmsNorm(yn, ewt));
    double entries = 2;
    for (int is = 1; is < 4; ++is) {
      for (int j = 0; j < is; ++j) c[j] = h * 0.25 * (j + 1), X[j] = F[j];
      c[is] = 1.0, X[is] = yn;
      N_VLinearCombination(is + 1, c, X, y);
      if (!copy.take(Y, N_VGetArrayPointer(F[is])))  // the right-hand side's copy (first step only)
        pdlab::arkode_ops::copy(Y + half, half, N_VGetArrayPointer(F[is]));
      entries += is + 1 + 1 + 0.5;  // the combination, then v's half written
    }
    for (int j = 0; j < 4; ++j) c[j] = h * 0.2, X[j] = F[j];
    c[4] = 1.0, X[4] = yn;
    N_VLinearCombination(5, c, X, y);
    N_VScale(1.0, y, hist);
    copy.take(Y, N_VGetArrayPointer(F[0]));  // the first stage: never a stage's sum before it
    pdlab::arkode_ops::copy2(Y + half, N_VGetArrayPointer(F[0]), N_VGetArrayPointer(kept), N_VGetArrayPointer(F[0]) + half,
                             half);
    N_VScale(1.0, F[0], fn);
    N_VScale(1.0, y, yn);
    entries += 6 + 2 + 2 + 2 + 2;
    return 8.0 * entries * static_cast<double>(n);
  }
};

void BM_arkode_vector_ops(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  const size_t n = 4 * paper_plate().n();
  VectorStep v(n);
  double bytes = v.step(0.0);
  for (auto _ : st) bytes = v.step(0.0);  // h = 0: the values stay as they are
  st.counters["bytes_per_step"] = bytes;
  st.counters["bytes_per_s"] = benchmark::Counter(bytes * static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}

void BM_stream_triad(benchmark::State& st) {
  omp_set_num_threads(static_cast<int>(st.range(0)));
  const long n = static_cast<long>(4 * paper_plate().n());
  std::vector<std::vector<double>> v(10, std::vector<double>(static_cast<size_t>(n), 1e-3));
  int k = 0;
  for (auto _ : st) {
    double* a = v[k % 10].data();
    const double* b = v[(k + 1) % 10].data();
    const double* c = v[(k + 2) % 10].data();
#pragma omp parallel for simd schedule(static)
    for (long i = 0; i < n; ++i) a[i] = b[i] + 0.0 * c[i];
    benchmark::DoNotOptimize(a);
    ++k;
  }
  st.counters["bytes_per_s"] =
      benchmark::Counter(24.0 * static_cast<double>(n) * static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}

#ifdef PDLAB_MPIEXEC
// The MPI build on one rank against the plain process: each iteration runs the paper's run
// plainly and under `mpirun -np 1` (MPI started, every reduction of comm.hpp through MPI's
// one-rank communicator), back to back so that both see the same machine load; the counter is
// the ratio of their stepping rates (mpirun / plain), its median over the repetitions.
void BM_mpi_one_rank(benchmark::State& st) {
  const std::string out = "/tmp/pdlab_bench_mpi1_" + std::to_string(getpid());
  std::vector<std::string> mpirun = {PDLAB_MPIEXEC, "-np", "1", "-x", "OMP_NUM_THREADS=1"};
  if (geteuid() == 0) mpirun.insert(mpirun.begin() + 1, "--allow-run-as-root");
  double ratio = 0, plain = 0, mpi = 0;
  try {
    for (auto _ : st) {
      const ChildRun p = run_child(1, out, {});
      const ChildRun m = run_child(1, out, {}, mpirun);
      st.SetIterationTime(p.wall + m.wall);
      const auto rate = [](const ChildRun& r) {
        return r.summary["rhs_evaluations"].get<double>() * r.summary["directed_bonds"].get<double>() /
               r.summary["wall_time_s"].get<double>();
      };
      if (m.summary["ranks"].get<int>() != 1) throw std::runtime_error("mpirun -np 1 did not run on one rank");
      plain += rate(p), mpi += rate(m), ratio += rate(m) / rate(p);
    }
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
  }
  const double n = child_runs_done(st, out);
  st.counters["plain_bond_updates_per_s"] = plain / n;
  st.counters["mpi_bond_updates_per_s"] = mpi / n;
  st.counters["mpi_over_plain"] = ratio / n;
}
#endif

// Keeps the median of each benchmark (name -> seconds per iteration, counters).
class Collector : public benchmark::ConsoleReporter {
public:
  Collector() : ConsoleReporter(OO_Tabular) {}
  struct Result {
    double seconds = 0, cpu_seconds = 0;  // real and main-thread CPU time per iteration
    benchmark::UserCounters counters;
  };
  std::map<std::string, Result> median;
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.error_occurred) continue;
      const bool agg = r.run_type == Run::RT_Aggregate;
      if (agg && r.aggregate_name != "median") continue;
      // One repetition has no aggregates: keep its run itself.
      const std::string name = r.run_name.function_name + "/" + r.run_name.args;
      if (!agg && median.count(name)) continue;
      const double unit = benchmark::GetTimeUnitMultiplier(r.time_unit);
      median[name] = {r.GetAdjustedRealTime() / unit, r.GetAdjustedCPUTime() / unit, r.counters};
    }
  }
};

void print_summary(const Collector& c) {
  const auto get = [&](const std::string& name, int threads) -> const Collector::Result* {
    const auto it = c.median.find(name + "/" + std::to_string(threads));
    return it == c.median.end() ? nullptr : &it->second;
  };
  const auto rate = [](const Collector::Result* r) { return r ? r->counters.at("bonds").value / r->seconds : 0.0; };
  std::printf("\n== summary (medians; %u cores on this machine; OMP_WAIT_POLICY=%s) ==\n",
              static_cast<unsigned>(sysconf(_SC_NPROCESSORS_ONLN)),
              std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "(default)");
  // On one thread the CPU time is the core's own time: on a machine shared with other work the
  // real-time rate drops, the per-CPU-second rate much less.
  std::printf("%-34s %12s %12s %10s %14s\n", "bond updates per second", "1 thread", "2 threads", "2T/1T",
              "1T per CPU-s");
  const char* rows[][2] = {{"BM_fused", "RHS alone: break + force, mixed"},
                           {"BM_rhs", "force only, mixed"},
                           {"BM_rhs_avx2", "force only, mixed, AVX2"},
                           {"BM_rhs_scalar", "force only, mixed, scalar"},
                           {"BM_fused_double", "break + force, double"},
                           {"BM_energy", "strain energy density, mixed"},
                           {"BM_register_limit", "arithmetic limit (registers only)"},
                           {"BM_plain_fused", "plain fused loop"},
                           {"BM_reference_loop", "textbook double loop"},
                           {"BM_sb_fused", "state-based: break + dil. + force"},
                           {"BM_sb_rhs", "state-based: dil. + force"},
                           {"BM_sb_fused_avx2", "state-based: break+dil.+force, AVX2"},
                           {"BM_sb_fused_scalar", "state-based: b+d+f, SSE2"},
                           {"BM_sb_fused_double", "state-based: b+d+f, double"},
                           {"BM_sb_energy", "state-based: energy density"}};
  for (const auto& row : rows) {
    const double r1 = rate(get(row[0], 1)), r2 = rate(get(row[0], 2));
    if (r1 == 0 && r2 == 0) continue;
    const Collector::Result* one = get(row[0], 1);
    const double c1 = one && one->cpu_seconds > 0 ? one->counters.at("bonds").value / one->cpu_seconds : 0.0;
    std::printf("%-34s %12.3g %12.3g %10.2f %14.3g\n", row[1], r1, r2, r1 > 0 ? r2 / r1 : 0.0, c1);
  }
  if (const double lim = rate(get("BM_register_limit", 1)); lim > 0)
    std::printf("1 thread against the arithmetic limit: force only %.0f%%, break + force %.0f%%\n",
                100.0 * rate(get("BM_rhs", 1)) / lim, 100.0 * rate(get("BM_fused", 1)) / lim);
  for (int t : {1, 2}) {
    const double f = rate(get("BM_fused", t));
    const double p = rate(get("BM_plain_fused", t)), ref = rate(get("BM_reference_loop", t));
    if (f > 0 && p > 0 && ref > 0)
      std::printf("ratio, %d thread%s: RHS alone / plain fused loop %.2f, / textbook loop %.2f\n", t, t > 1 ? "s" : "",
                  f / p, f / ref);
  }
  for (int t : {1, 2}) {
    const double sb = rate(get("BM_sb_fused", t)), bb = rate(get("BM_fused", t));
    if (sb > 0 && bb > 0)
      std::printf("ratio, %d thread%s: state-based / bond-based, each its velocity-Verlet pass(es) (break + force): %.3f\n",
                  t, t > 1 ? "s" : "", sb / bb);
  }
  if (const Collector::Result* m = get("BM_mpi_one_rank", 1))
    std::printf("MPI build on one rank (mpirun -np 1, 1 thread) / plain process: %.3f (%.3g against %.3g bond updates/s "
                "over the stepping, the whole run)\n", m->counters.at("mpi_over_plain").value,
                m->counters.at("mpi_bond_updates_per_s").value, m->counters.at("plain_bond_updates_per_s").value);
  for (int t : {1, 2}) {
    const Collector::Result* w = get("BM_sb_whole_run", t);
    if (!w) continue;
    const auto& C = w->counters;
    std::printf("whole run, state-based, %d thread%s: pdlab run %.2f s wall (setup %.2f s, stepping %.2f s, model %.2f s), "
                "%.3g bond updates/s over the stepping\n",
                t, t > 1 ? "s" : "", C.at("process_wall_s").value, C.at("setup_s").value, C.at("stepping_s").value,
                C.at("model_s").value, C.at("bond_updates_per_s").value);
  }
  for (int t : {1, 2}) {
    const Collector::Result* w = get("BM_arkode_whole_run", t);
    if (!w) continue;
    const auto& C = w->counters;
    const double vv_step = C.at("vv_model_s").value / C.at("vv_steps").value;
    std::printf("ARKODE Bogacki-Shampine 4(2)3 at the paper's dt, %d thread%s, back to back with velocity Verlet: stepping "
                "%.2f s against %.2f s (%.2fx); model %.2f s, outside the model %.1f%% of the stepping (target <= 25%%); "
                "stepping / (%.0f right-hand sides x velocity Verlet's model time per step, %.3f ms) = %.2f (target <= 1.25)\n",
                t, t > 1 ? "s" : "", C.at("arkode_stepping_s").value, C.at("vv_stepping_s").value, C.at("arkode_over_vv").value,
                C.at("arkode_model_s").value, 100.0 * C.at("arkode_outside_share").value, C.at("arkode_rhs").value,
                1e3 * vv_step, C.at("arkode_over_rhs_target").value);
    const Collector::Result* ops = get("BM_arkode_vector_ops", t);
    const Collector::Result* triad = get("BM_stream_triad", t);
    if (!ops || !triad) continue;
    const double bytes = ops->counters.at("bytes_per_step").value, bw = triad->counters.at("bytes_per_s").value;
    const double steps = C.at("vv_steps").value, model = C.at("arkode_model_s").value;
    const double least = steps * bytes / bw;  // the vector operations at the triad's bandwidth
    std::printf("  ERKStep's vector operations per step: %.1f MB at %.1f GB/s, %.3f ms (a triad over the same working set: "
                "%.1f GB/s, so at least %.3f ms: an outside-the-model share of at least %.1f%% of this run; "
                "measured / that: %.2f)\n",
                bytes / 1e6, ops->counters.at("bytes_per_s").value / 1e9, 1e3 * ops->seconds, bw / 1e9, 1e3 * bytes / bw,
                100.0 * least / (model + least), C.at("arkode_outside_share").value / (least / (model + least)));
  }
  for (int t : {1, 2}) {
    const Collector::Result* w = get("BM_whole_run", t);
    if (!w) continue;
    const auto& C = w->counters;
    const double step = C.at("stepping_s").value;
    std::printf("whole run, %d thread%s: pdlab run %.2f s wall (setup %.2f s, stepping %.2f s), %.3g bond updates/s "
                "over the stepping", t, t > 1 ? "s" : "", C.at("process_wall_s").value, C.at("setup_s").value, step,
                C.at("bond_updates_per_s").value);
    std::printf("\n");
    if (C.count("framework_share"))
      std::printf("  framework (loads' power, observers, samples, output): %.1f%% of the stepping, measured in each run "
                  "(1 - model_time_s / wall_time_s)\n  velocity Verlet's point updates add %.1f%% to a fused pass "
                  "folded into it (%.1f%% as two loops around it), interleaved\n",
                  100.0 * C.at("framework_share").value, 100.0 * C.at("point_update_share").value,
                  100.0 * C.at("point_update_share_in_turn").value);
    const double bonds = C.at("bonds").value, rss = C.at("peak_rss_bytes").value;
    if (t == 1)
      std::printf("memory: peak RSS of pdlab run %.1f MiB = %.1f B per directed bond (all arrays, %.0f bonds); the "
                  "mixed loop streams 8 B per directed bond (float kf + float threshold)\n",
                  rss / 1048576.0, rss / bonds, bonds);
  }
}

}  // namespace

// BM_whole_run first: a forked child records its parent's resident memory as its own peak
// (Linux counts the old address space at exec), so it runs before any plate is built here.
BENCHMARK(BM_whole_run)->Arg(1)->Arg(2)->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_sb_whole_run)->Arg(1)->Arg(2)->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_arkode_whole_run)->Arg(1)->Arg(2)->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
#ifdef PDLAB_MPIEXEC
BENCHMARK(BM_mpi_one_rank)->Arg(1)->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);
#endif
BENCHMARK(BM_fused)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sb_fused)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sb_rhs)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sb_fused_avx2)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sb_fused_scalar)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sb_fused_double)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sb_energy)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rhs)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rhs_avx2)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rhs_scalar)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_fused_double)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_verlet_step)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_energy)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_register_limit)->Arg(1)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_plain_fused)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_reference_loop)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_arkode_vector_ops)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_stream_triad)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMicrosecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Collector c;
  benchmark::RunSpecifiedBenchmarks(&c);
  print_summary(c);
  benchmark::Shutdown();
  return 0;
}
