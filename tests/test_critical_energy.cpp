// Verification of the critical-energy failure rule (models/failure/critical_energy.cpp,
// docs/model.md sec. 2a), bond-based model:
//   a. breaking every bond across a straight line, each holding the critical work w_c per unit
//      volume squared, costs G0 per unit length (G0 = 2 h w_c d^3 / 3, Foster, Silling & Chen 2011
//      in 2D), within the lattice's quadrature error (the same tolerances as the critical-stretch
//      check in test_verification.cpp)
//   b. constant kernel: s_c(|xi|) = sqrt(3 G0 / (h c0 d^3 |xi|)) exactly, i.e. s_c |xi|^(1/2)
//      is one constant over the family
//   c. a fracture run dissipates at least the work its broken bonds held when they broke
//   d. the state-based model refuses the rule: exit 2, one line naming model.failure
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/micromodulus.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

constexpr double kE = 8e9, kRho = 1000, kG0 = 100;  // homogeneous test material

// A homogeneous nx x ny plate (cells dx) with the critical-energy rule, as experiment-file text.
std::string plate(int nx, int ny, double dx, long m, const std::string& kernel, const std::string& extra = "") {
  return fmt::format(
      "[experiment]\nname = \"critical_energy\"\n"
      "[geometry]\nlength = {}\nwidth = {}\n"
      "[discretization]\ndx = {}\nm = {}\n"
      "[material]\ngradient = \"homogeneous\"\nE = {}\nrho = {}\nG0 = {}\n"
      "[model]\nmicromodulus = \"{}\"\nbond = \"average\"\nfailure = \"critical_energy\"\n{}"
      "[time]\nend = 1.0\ndt = 1.0e-3\n",
      nx * dx, ny * dx, dx, m, kE, kRho, kG0, kernel, extra);
}

// Over the bonds of one interior row's points i left of a vertical line to j right of it, per
// that row's share of the line (dx h), divided by G0 (every row is the same):
//   total: each bond holding w_c = 3 G0 / (2 h d^3) per unit volume squared, w_c beta V_j V_i
//   model: the work each holds at the model's own s_c, (1/2) cv s_c^2 |xi| V_i (cv = c beta V_j),
//          over the bonds that can break (c > 0; s_c finite)
// and `exact`: whether every such bond holds exactly w_c beta V_j V_i (relative 1e-12).
struct LineEnergy {
  double total = 0, model = 0;
  bool exact = true;
};
LineEnergy line_energy(const std::string& kernel, long m) {
  register_builtin_plugins();
  const double dx = 1e-3;
  const int nx = static_cast<int>(2 * m + 4), ny = static_cast<int>(2 * m + 3);
  System sys(load_experiment_text(plate(nx, ny, dx, m, kernel), "ce.toml"));
  const BondFamily& B = sys.bonds();
  const Points& P = sys.points();
  const std::vector<double>& cv = test::bond_array(sys, "micromodulus_volume");
  const std::vector<double>& sc = test::bond_array(sys, "critical_stretch");
  const double d = sys.horizon(), h = P.thickness;
  const double wc = 3 * kG0 / (2 * h * d * d * d);
  const double line = (nx / 2) * dx;
  LineEnergy e;
  for (int ci = 0; ci < nx; ++ci) {
    const size_t i = P.index(ci, ny / 2);
    if (P.x[i] > line) continue;
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      if (P.x[B.nbr[k]] <= line) continue;
      e.total += wc * B.wv[k] * P.vol[i];
      if (!std::isfinite(sc[k])) continue;
      const double held = 0.5 * cv[k] * sc[k] * sc[k] * B.len[k];
      e.model += held * P.vol[i];
      if (std::abs(held - wc * B.wv[k]) > 1e-12 * wc * B.wv[k]) e.exact = false;
    }
  }
  const double per = dx * h * kG0;
  e.total /= per, e.model /= per;
  return e;
}

}  // namespace

TEST_CASE("critical energy: breaking every bond across a line, each at w_c = 3 G0/(2 h d^3), costs G0 per unit length") {
  register_builtin_plugins();
  for (const std::string kernel : {"constant", "conical"}) {
    CAPTURE(kernel);
    LineEnergy e[9];
    std::string total = fmt::format("critical energy, sum of w_c beta V_i V_j across a grid-aligned line / G0, {} kernel:", kernel);
    std::string model = "  held by the bonds that can break (c > 0):";
    for (long m = 2; m <= 8; ++m) {
      e[m] = line_energy(kernel, m);
      total += fmt::format("  m={}: {:.4f}", m, e[m].total);
      model += fmt::format("  m={}: {:.4f}", m, e[m].model);
      CHECK(e[m].exact);  // the model's s_c stores exactly w_c in each bond
    }
    const std::string report = total + "\n" + model;
    MESSAGE(report);
    // The lattice's quadrature of the crossing bonds' volume, against G0 = 2 h w_c d^3 / 3: the
    // project's tolerances for the critical-stretch rule's same sum (test_verification.cpp).
    CHECK(e[4].total == doctest::Approx(1.0).epsilon(0.05));
    CHECK(e[8].total == doctest::Approx(1.0).epsilon(0.02));
    if (kernel == "constant") {  // every bond can break: the model holds the whole sum
      CHECK(e[4].model == doctest::Approx(e[4].total).epsilon(1e-12));
      CHECK(e[8].model == doctest::Approx(e[8].total).epsilon(1e-12));
    } else {
      // Conical: the partial-volume bonds whose centres lie at |xi| >= d have c = 0 and hold
      // nothing; their share (docs/model.md sec. 2a) shrinks as m grows.
      CHECK(e[8].model < e[8].total);
      CHECK(e[8].total - e[8].model < e[4].total - e[4].model);
    }
  }
}

TEST_CASE("critical energy: constant kernel s_c = sqrt(3 G0/(h c0 d^3 |xi|)), so s_c |xi|^(1/2) is one constant") {
  register_builtin_plugins();
  const double dx = 1e-3;
  const long m = 4;
  System sys(load_experiment_text(plate(11, 11, dx, m, "constant"), "ce.toml"));
  const BondFamily& B = sys.bonds();
  const std::vector<double>& sc = test::bond_array(sys, "critical_stretch");
  const double d = sys.horizon(), h = sys.points().thickness;
  // c0 of the constant kernel in closed form, 9 E / (pi h d^3) (docs/model.md sec. 2).
  const double c0 = 9 * kE / (std::numbers::pi * h * d * d * d);
  const double expect = std::sqrt(3 * kG0 / (h * c0 * d * d * d));  // s_c |xi|^(1/2)
  double lo = 1e300, hi = 0, shortest = 0, longest = 0, len_lo = 1e300, len_hi = 0;
  for (size_t k = 0; k < B.size(); ++k) {
    const double r = sc[k] * std::sqrt(B.len[k]);
    lo = std::min(lo, r), hi = std::max(hi, r);
    if (B.len[k] < len_lo) len_lo = B.len[k], shortest = sc[k];
    if (B.len[k] > len_hi) len_hi = B.len[k], longest = sc[k];
  }
  CHECK(lo == doctest::Approx(expect).epsilon(1e-12));
  CHECK(hi == doctest::Approx(expect).epsilon(1e-12));
  // Long bonds break at the smaller stretch, in the ratio sqrt(len_lo / len_hi).
  CHECK(longest < shortest);
  CHECK(longest / shortest == doctest::Approx(std::sqrt(len_lo / len_hi)).epsilon(1e-12));
  // At |xi| = 3d/4 it equals the critical-stretch rule's s0 = sqrt(4 pi G0 / (9 E d)): same G0.
  CHECK(expect / std::sqrt(0.75 * d) == doctest::Approx(std::sqrt(4 * std::numbers::pi * kG0 / (9 * kE * d))).epsilon(1e-12));
}

TEST_CASE("critical energy: a fracture run dissipates at least the work its broken bonds held") {
  register_builtin_plugins();
  const double dx = 1e-3;
  const long m = 3;
  System sys(load_experiment_text(plate(12, 12, dx, m, "conical"), "ce.toml"));
  const BondFamily& B = sys.bonds();
  const Points& P = sys.points();
  const std::vector<double>& cv = test::bond_array(sys, "micromodulus_volume");
  const std::vector<double>& sc = test::bond_array(sys, "critical_stretch");
  // A uniaxial stretch in y, released from rest, at twice the family's smallest s_c: the nearly
  // vertical bonds of middle length break, the horizontal ones and the stiff short ones hold.
  double sc_min = 1e300;
  for (double v : sc) sc_min = std::min(sc_min, v);
  const double s = 2 * sc_min;
  for (size_t i = 0; i < sys.n(); ++i) sys.u()[2 * i + 1] = s * P.y[i];
  const double e0 = sys.strain_energy();
  const auto* info = Registry<Integrator>::instance().find("velocity_verlet");
  REQUIRE(info != nullptr);
  auto vv = info->make(default_params(info->params));
  const double h = 0.5 * sys.stable_dt();
  vv->init(sys, 0.0, h);
  vv->advance_to(200 * h);
  // The work a broken pair held when it broke: at least w_c V_i V_j beta = (1/2) cv s_c^2 |xi| V_i,
  // counted once per pair (from its lower end).
  double held = 0;
  size_t pairs = 0;
  for (size_t i = 0; i < P.n; ++i)
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
      if (B.broken[k] && B.nbr[k] > i) held += 0.5 * cv[k] * sc[k] * sc[k] * B.len[k] * P.vol[i], ++pairs;
  const double dissipated = e0 - sys.kinetic_energy() - sys.strain_energy();  // no loads: no work
  MESSAGE(fmt::format("broken pairs {} of {}, held {:.6e} J, dissipated {:.6e} J", pairs, B.size() / 2, held, dissipated));
  REQUIRE(pairs > 0);
  CHECK(pairs < B.size() / 2);
  CHECK(dissipated >= held);
}

TEST_CASE("critical energy: the state-based model refuses it, exit 2, one line naming model.failure, nothing written") {
  const test::TempDir dir("critical_energy", "refusal");
  const auto file = dir / "bad.toml";
  std::string text = plate(10, 10, 1e-3, 3, "conical");
  const std::string key = "[model]\n";
  text.replace(text.find(key), key.size(), "[model]\nrhs = \"state_based\"\n");
  test::write_text(file, text);
  const auto out = dir / "out";
  const auto log = dir / "log.txt";
  const int rc = test::shell(
      fmt::format("{} run {} --out {} > {} 2>&1", PDLAB_EXE, test::quote(file), test::quote(out), test::quote(log)));
  const std::string msg = test::read_text(log);
  CAPTURE(msg);
  CHECK(rc == 2);
  CHECK(test::lines(msg).size() == 1);
  CHECK(test::contains(msg, "bad.toml"));
  CHECK(test::contains(msg, "model.failure"));
  CHECK_FALSE(std::filesystem::exists(out));
}
