// Speed never changes an answer. Nothing here is timed: these tests check that the
// fast paths give the results of the plain ones.
//   1. velocity Verlet on a small cracked graded plate, bonds breaking: bit-identical state and
//      broken flags on 1, 2 and 3 threads, in mixed and in double precision; and bit-identical
//      across the mixed loops' instruction sets (scalar, AVX2, AVX-512, as this CPU has them),
//      which bond_kernels.hpp promises (same IEEE operations, same summation order).
//   2. velocity Verlet's step folded into the mixed pass (System::verlet_step) against the same
//      operations in turn, bit for bit, with loads, breaking, energy at samples and the damage
//      kept up to date row by row.
//   3. twin bonds in mixed precision: with stretches spread around s0, a bond and its twin break
//      in the same pass, in break_bonds and in the fused pass; the mixed break decisions agree
//      with double ones except for bonds whose stretch lies within float rounding of s0.
//   4. rousseau_single at paper resolution (experiments/rousseau_single.toml), mixed against an
//      all-double run: the same crack initiation step and damage differing in < 0.5% of the
//      points at the end (the criterion).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <omp.h>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

// A 40 x 20 mm plate graded along y (end values of docs/model.md sec. 11), a 6 mm edge crack at the
// bottom centre, pulled at the top centre: the crack starts to run within the 500 steps.
std::string cracked_plate(const std::string& rhs_params) {
  return "[experiment]\nname = \"perf_plate\"\n"
         "[geometry]\nlength = 0.040\nwidth = 0.020\nthickness = 0.001\n"
         "[discretization]\ndx = 0.5e-3\nm = 4\n"
         "[material]\ngradient = \"linear\"\naxis = \"y\"\n"
         "[material.from]\nE = 3.811e9\nrho = 948.0\nK_IC = 2.1e6\n"
         "[material.to]\nE = 11.13e9\nrho = 1812.0\nK_IC = 3.6e6\n"
         "[model]\nmicromodulus = \"conical\"\nbond = \"composite_weighted\"\nfracture = true\n"
         "[model.bond_based]\n" + rhs_params + "\n"
         "[[crack]]\nfrom = [0.020, 0.0]\nto = [0.020, 0.006]\n"
         "[[load]]\nkind = \"traction\"\nedge = \"top\"\nspan = [0.010, 0.030]\ntraction = [0.0, 1.0e8]\n"
         "[time]\nend = 20.0e-6\ndt = 0.04e-6\n";
}

struct Outcome {
  std::vector<double> state;
  std::vector<uint8_t> broken;
  size_t broken_directed = 0;
};

Outcome run_plate(const std::string& rhs_params, int threads) {
  register_builtin_plugins();
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  const ExperimentConfig cfg = load_experiment_text(cracked_plate(rhs_params), "perf_plate.toml");
  System S(cfg);
  const auto* info = Registry<Integrator>::instance().find("velocity_verlet");
  auto integ = info->make(default_params(info->params));
  integ->init(S, 0.0, *cfg.time.dt);
  integ->advance_to(cfg.time.end);
  omp_set_num_threads(saved);
  return {S.state().y(), S.bonds().broken, S.counters().broken_directed};
}

// Bitwise equality of two double arrays (== would call -0 and +0 equal).
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

bool isa_available(const std::string& simd) {
  try {
    register_builtin_plugins();
    const ExperimentConfig cfg = load_experiment_text(cracked_plate("simd = \"" + simd + "\""), "perf_plate.toml");
    System S(cfg);  // the plugin refuses an instruction set this CPU lacks
    return true;
  } catch (const InputError&) {
    return false;
  }
}

}  // namespace

TEST_CASE("threads: velocity Verlet with bonds breaking gives bit-identical fields on 1, 2 and 3 threads") {
  for (const std::string precision : {"mixed", "double"}) {
    CAPTURE(precision);
    const std::string p = fmt::format("precision = \"{}\"", precision);
    const Outcome one = run_plate(p, 1);
    // The load must have broken bonds beyond the pre-crack, or breaking is not exercised.
    MESSAGE(fmt::format("{}: {} directed bonds broken in 500 steps", precision, one.broken_directed));
    REQUIRE(one.broken_directed > 100);
    for (int threads : {2, 3}) {
      CAPTURE(threads);
      const Outcome many = run_plate(p, threads);
      CHECK(many.broken_directed == one.broken_directed);
      CHECK(many.broken == one.broken);
      CHECK(same_bits(many.state, one.state));
    }
  }
}

TEST_CASE("threads: the scalar, AVX2 and AVX-512 mixed loops give bit-identical fields") {
  const Outcome ref = run_plate("simd = \"scalar\"", 2);
  REQUIRE(ref.broken_directed > 100);
  int compared = 0;
  for (const char* simd : {"avx2", "avx512", "auto"}) {
    CAPTURE(simd);
    if (!isa_available(simd)) {
      MESSAGE(fmt::format("{}: not on this CPU, skipped", simd));
      continue;
    }
    const Outcome o = run_plate(fmt::format("simd = \"{}\"", simd), 2);
    CHECK(o.broken_directed == ref.broken_directed);
    CHECK(o.broken == ref.broken);
    CHECK(same_bits(o.state, ref.state));
    ++compared;
  }
  CHECK(compared >= 1);  // "auto" always runs
}

TEST_CASE("velocity Verlet: the step folded into the mixed pass equals kick, drift, break + force, kick in turn, bit for bit") {
  // System::fused_verlet_step hands the point updates to the model (bond_based.cpp: the drift in the
  // pass that makes the float copy of u, the closing kick where each row's acceleration is
  // written; the System redoes the loaded points' kick). It promises the same numbers as the
  // operations one after the other; here with a traction and a ramped velocity load, bonds
  // breaking, the strain energy taken from the fused pass at samples, and the damage kept up to
  // date row by row against one full recount.
  register_builtin_plugins();
  const std::string velocity_load =
      "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.0], [0.004, 0.002]]\nvelocity = [0.0, -2.0]\n"
      "history = [[0.0, 0.0], [5.0e-6, 1.0]]\n";
  for (const bool fracture : {true, false}) {
    for (const char* simd : {"scalar", "avx2", "avx512"}) {
      if (!isa_available(simd)) continue;
      CAPTURE(fracture);
      CAPTURE(simd);
      std::string text = cracked_plate(fmt::format("simd = \"{}\"", simd)) + velocity_load;
      if (!fracture) text.replace(text.find("fracture = true"), 15, "fracture = false");
      const ExperimentConfig cfg = load_experiment_text(text, "perf_plate.toml");
      System A(cfg), B(cfg);
      const size_t m = 2 * A.n();
      std::vector<double> aA(m), aB(m), WA, WB;
      A.acceleration(0.0, A.u(), aA.data());
      B.acceleration(0.0, B.u(), aB.data());
      const double h = *cfg.time.dt, half = 0.5 * h;
      bool energies_same = true, checked_finite = true;
      int samples = 0;
      for (int step = 1; step <= 500; ++step) {
        const double t1 = step * h;
        const bool sample = step % 50 == 0;
        if (sample) A.want_strain_energy_at(t1);
        REQUIRE(A.fused_verlet_step(t1, half, h, half, aA.data()));
        checked_finite = checked_finite && A.take_state_check() == System::StateCheck::finite;
        double *u = B.u(), *v = B.v();
        for (size_t k = 0; k < m; ++k) {
          v[k] += half * aB[k];
          u[k] += h * v[k];
        }
        B.break_and_accelerate(t1, u, aB.data());
        for (size_t k = 0; k < m; ++k) v[k] += half * aB[k];
        if (sample) {
          A.strain_energy_density(WA);  // from the fused pass
          B.strain_energy_density(WB);  // the energy loop on its own
          energies_same = energies_same && same_bits(WA, WB) && A.strain_energy() == B.strain_energy();
          A.damage();  // brought up to date from the rows that lost bonds since the last sample
          ++samples;
        }
      }
      CHECK(samples == 10);
      CHECK(checked_finite);
      CHECK(energies_same);
      CHECK(same_bits(A.state().y(), B.state().y()));
      CHECK(same_bits(aA, aB));
      CHECK(A.bonds().broken == B.bonds().broken);
      CHECK(A.counters().broken_directed == B.counters().broken_directed);
      CHECK(A.counters().initiation_time == B.counters().initiation_time);
      if (fracture) CHECK(A.counters().broken_directed > 100);
      else CHECK(A.counters().broken_directed == 0);
      CHECK(same_bits(A.damage(), B.damage()));  // row by row against B's single full count
    }
  }
}

TEST_CASE("velocity Verlet: the fused step reports a NaN or Inf in the new u or v at once (every ISA, inner and edge rows)") {
  // The run's observer skips its scan of the state when the step checked it (take_state_check):
  // the check must see a bad u (the drift's test) and a bad v that only the closing kick makes
  // (u finite but beyond float range, so the forces and then v turn NaN: the kick's test).
  register_builtin_plugins();
  for (const char* simd : {"scalar", "avx2", "avx512"}) {
    if (!isa_available(simd)) continue;
    CAPTURE(simd);
    const ExperimentConfig cfg = load_experiment_text(cracked_plate(fmt::format("simd = \"{}\"", simd)), "perf_plate.toml");
    const int nx = System(cfg).points().nx;
    // An inner point (its row in a group of like rows) and a corner (a single row).
    for (const size_t point : {static_cast<size_t>(10 * nx + nx / 2), size_t{0}}) {
      for (const int fault : {0, 1, 2}) {  // none; u = NaN; v at the edge of double range
        CAPTURE(point);
        CAPTURE(fault);
        System S(cfg);
        std::vector<double> a(2 * S.n());
        S.acceleration(0.0, S.u(), a.data());
        if (fault == 1) S.u()[2 * point + 1] = std::numeric_limits<double>::quiet_NaN();
        if (fault == 2) S.v()[2 * point] = std::numeric_limits<double>::max();
        const double h = *cfg.time.dt;
        REQUIRE(S.fused_verlet_step(h, 0.5 * h, h, 0.5 * h, a.data()));
        const bool scan_bad = std::any_of(S.state().y().begin(), S.state().y().end(), [](double x) { return !std::isfinite(x); });
        CHECK(scan_bad == (fault != 0));
        if (fault == 2) CHECK(std::isfinite(S.u()[2 * point]));  // only v went bad
        CHECK(S.take_state_check() == (scan_bad ? System::StateCheck::nonfinite : System::StateCheck::finite));
        CHECK(S.take_state_check() == System::StateCheck::unchecked);  // taken once
      }
    }
  }
}

TEST_CASE("twins: in mixed precision a bond and its twin break in the same pass; decisions match double's") {
  register_builtin_plugins();
  const std::vector<std::string> isas = {"scalar", "avx2", "avx512"};
  std::vector<uint8_t> first_broken;
  for (const auto& simd : isas) {
    CAPTURE(simd);
    if (!isa_available(simd)) continue;
    for (int fused = 0; fused < 2; ++fused) {
      CAPTURE(fused);
      const ExperimentConfig cfg = load_experiment_text(cracked_plate("simd = \"" + simd + "\""), "perf_plate.toml");
      System S(cfg);
      const BondFamily& B = S.bonds();
      // A uniform isotropic stretch at the median s0 (s0 varies ~1.7x over the graded plate) plus
      // displacement noise of 1% of s0 dx: about half the intact bonds exceed their s0, many of
      // them by little.
      const std::vector<double>& s0 = test::bond_array(S, "critical_stretch");
      std::vector<double> s0s(s0.begin(), s0.end());
      std::nth_element(s0s.begin(), s0s.begin() + s0s.size() / 2, s0s.end());
      const double eps = s0s[s0s.size() / 2];
      std::mt19937 rng(7);
      std::uniform_real_distribution<double> noise(-1.0, 1.0);
      for (size_t i = 0; i < S.n(); ++i) {
        S.u()[2 * i] = eps * (S.points().x[i] - 0.020) + 0.01 * eps * S.points().dx * noise(rng);
        S.u()[2 * i + 1] = eps * (S.points().y[i] - 0.010) + 0.01 * eps * S.points().dx * noise(rng);
      }
      const std::vector<uint8_t> before = B.broken;
      std::vector<double> a(2 * S.n());
      if (fused)
        S.break_and_accelerate(0.0, S.u(), a.data());
      else
        S.break_bonds(0.0, S.u());
      size_t newly = 0, mismatched = 0;
      for (size_t k = 0; k < B.size(); ++k) {
        newly += B.broken[k] && !before[k];
        mismatched += B.broken[k] != B.broken[B.twin[k]];
      }
      MESSAGE(fmt::format("{} {}: {} of {} directed bonds broke", simd, fused ? "fused" : "break_bonds", newly, B.size()));
      CHECK(newly > B.size() / 20);  // the field does break many bonds ...
      CHECK(newly < B.size() * 9 / 10);  // ... but not all: the threshold is exercised
      CHECK(mismatched == 0);
      CHECK(S.counters().broken_directed % 2 == 0);
      // kf is zero exactly where broken (the double copy the writers and energies use).
      size_t kf_wrong = 0;
      const std::vector<double>& kf = test::bond_array(S, "force_constant");
      for (size_t k = 0; k < B.size(); ++k) kf_wrong += B.broken[k] ? kf[k] != 0.0 : false;
      CHECK(kf_wrong == 0);
      // Every instruction set and both passes break the same bonds.
      if (first_broken.empty()) first_broken = B.broken;
      CHECK(B.broken == first_broken);

      // Against the double break test on the same field: a bond decides differently only when
      // its stretch lies within float rounding of s0 (|s - s0| < 1e-5 s0 here; float rounding
      // of u - u_c and of thr is about 1e-7 relative to the stretch).
      const ExperimentConfig cd = load_experiment_text(cracked_plate("precision = \"double\""), "perf_plate.toml");
      System D(cd);
      std::copy(S.state().y().begin(), S.state().y().end(), D.state().y().begin());
      D.break_bonds(0.0, D.u());
      size_t differ = 0, unexplained = 0;
      for (size_t k = 0; k < B.size(); ++k) {
        if (B.broken[k] == D.bonds().broken[k]) continue;
        ++differ;
        size_t i = 0;
        while (B.offset[i + 1] <= k) ++i;
        const uint32_t j = B.nbr[k];
        const double ex = S.points().x[j] - S.points().x[i] + S.u()[2 * j] - S.u()[2 * i];
        const double ey = S.points().y[j] - S.points().y[i] + S.u()[2 * j + 1] - S.u()[2 * i + 1];
        const double s = std::hypot(ex, ey) / B.len[k] - 1.0;
        unexplained += std::abs(s - s0[k]) > 1e-5 * s0[k];
      }
      MESSAGE(fmt::format("mixed and double break tests differ on {} of {} bonds", differ, B.size()));
      CHECK(unexplained == 0);
      CHECK(differ < B.size() / 1000);
    }
  }
  CHECK(!first_broken.empty());
}

TEST_CASE("precision: rousseau_single in mixed precision matches an all-double run (same initiation step, "
          "damage differing in < 0.5% of points)") {
  // The criterion, on the paper's plate and load (experiments/rousseau_single.toml), to
  // the end of the experiment (150 us, 3750 steps). No observers, no output: System and
  // integrator only, on all available threads (thread count does not change results, above).
  register_builtin_plugins();
  struct Run {
    std::optional<double> initiation;
    long steps = 0;
    std::vector<double> damage;
    size_t broken = 0;
  };
  const auto run = [](const char* precision) {
    const ExperimentConfig cfg = load_experiment(std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml",
                                                 {fmt::format("model.bond_based.precision=\"{}\"", precision)});
    System S(cfg);
    const auto* info = Registry<Integrator>::instance().find(cfg.time.integrator);
    auto integ = info->make(cfg.time.params);
    integ->init(S, 0.0, *cfg.time.dt);
    integ->advance_to(cfg.time.end);
    Run r;
    r.initiation = S.counters().initiation_time;
    r.steps = integ->steps();
    S.damage(r.damage);
    r.broken = S.counters().broken_directed;
    return r;
  };
  const Run mixed = run("mixed");
  const Run dbl = run("double");
  REQUIRE(mixed.initiation);
  REQUIRE(dbl.initiation);
  REQUIRE(mixed.damage.size() == dbl.damage.size());
  const double dt = 0.04e-6;  // the experiment's step
  const long step_m = std::lround(*mixed.initiation / dt), step_d = std::lround(*dbl.initiation / dt);
  size_t differ = 0;
  double worst = 0;
  for (size_t i = 0; i < dbl.damage.size(); ++i) {
    const double d = std::abs(mixed.damage[i] - dbl.damage[i]);
    differ += d > 1e-12;
    worst = std::max(worst, d);
  }
  const double frac = static_cast<double>(differ) / static_cast<double>(dbl.damage.size());
  MESSAGE(fmt::format("initiation step: mixed {}, double {}; broken directed bonds: mixed {}, double {}; damage differs "
                      "in {} of {} points ({:.4f}%), largest difference {:.3g}", step_m, step_d, mixed.broken, dbl.broken,
                      differ, dbl.damage.size(), 100 * frac, worst));
  CHECK(step_m == step_d);
  CHECK(*mixed.initiation == *dbl.initiation);  // the same step lands on the same time (t = n dt)
  CHECK(frac < 0.005);
}

TEST_CASE("energy: the mixed strain energy density matches the double one to 1e-5 and is the same on every ISA") {
  // W_i = sum_j c s^2 |xi| beta V_j / 4 (docs/model.md sec. 1) in both; the mixed loop evaluates s
  // in float without cancellation, so W differs from double by float rounding (~1e-7 relative).
  register_builtin_plugins();
  const Outcome moved = run_plate("precision = \"double\"", 2);  // a deformed, cracked state
  const auto density = [&](const std::string& params) {
    System S(load_experiment_text(cracked_plate(params), "perf_plate.toml"));
    S.state().y() = moved.state;
    S.set_broken(moved.broken);
    std::vector<double> W;
    S.strain_energy_density(W);
    return W;
  };
  const std::vector<double> ref = density("precision = \"double\"");
  const std::vector<double> scalar = density("simd = \"scalar\"");
  double wmax = 0, worst = 0;
  for (double w : ref) wmax = std::max(wmax, w);
  REQUIRE(wmax > 0);
  for (size_t i = 0; i < ref.size(); ++i) worst = std::max(worst, std::abs(scalar[i] - ref[i]) / wmax);
  MESSAGE(fmt::format("mixed vs double strain energy density: largest difference {:.2e} of max W", worst));
  CHECK(worst < 1e-5);
  for (const char* simd : {"avx2", "avx512"})
    if (isa_available(simd)) CHECK(same_bits(density(fmt::format("simd = \"{}\"", simd)), scalar));
}
