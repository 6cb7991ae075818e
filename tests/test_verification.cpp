// Verification suite: the discrete model against the analytic results it is built on
// (docs/model.md, sections 1-8). Each test case names the result it checks.
//   1. calibration: W of an isotropic expansion = E s^2 / (1 - nu), nu = 1/3; kernel moments and
//      c0, s0 in closed form (Ha & Bobaru 2010)
//   2. fracture energy: breaking every bond across a line costs G0 per unit length
//   3. wave speed: a plane (uniaxial-strain) front travels at sqrt(9E/(8 rho)), plane stress
//   4. momentum: internal forces sum to zero (pairwise, antisymmetric bond forces)
//   5. breaking: nothing breaks below s0; above it a bond breaks with its twin, once, for ever
//   6. pre-cracks remove exactly the bonds that cross the segment
//   7. gradient laws and bond rules: end values, monotonicity, symmetry (every registered plugin)
//   8. velocity Verlet: energy conservation at half the Silling-Askari step; the real stability
//      limit as a multiple of that estimate
//   9. cell-list neighbour search = brute force
// Plates are small so that the whole file runs in seconds.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <omp.h>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/material.hpp"
#include "pdlab/micromodulus.hpp"
#include "pdlab/neighbors.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"
#include "plane_pulse.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

constexpr double kPi = std::numbers::pi;

// A rectangular plate as experiment-file text; `extra` is appended verbatim (cracks, loads).
struct Plate {
  double length = 0.02, width = 0.02, dx = 1e-3;
  long m = 4;
  bool partial_volume = true;
  std::string kernel = "conical", bond = "average";
  bool fracture = true;
  // Homogeneous unless `gradient` names a graded law; then from/to along `axis`.
  std::string gradient = "homogeneous", axis = "y";
  double E = 8e9, rho = 1000, G0 = 100;                  // homogeneous values (c = 3000 m/s)
  double E1 = 10e9, rho1 = 1750, K1 = 2.2e6;             // graded: t = 0 end (docs/model.md sec. 11)
  double E2 = 4e9, rho2 = 1175, K2 = 1.4e6;              // graded: t = 1 end
  std::string extra;

  std::string toml() const {
    std::string t = fmt::format(
        "[experiment]\nname = \"verification\"\n"
        "[geometry]\nlength = {}\nwidth = {}\n"
        "[discretization]\ndx = {}\nm = {}\npartial_volume = {}\n",
        length, width, dx, m, partial_volume ? "true" : "false");
    if (gradient == "homogeneous")
      t += fmt::format("[material]\ngradient = \"homogeneous\"\nE = {}\nrho = {}\nG0 = {}\n", E, rho, G0);
    else
      t += fmt::format(
          "[material]\ngradient = \"{}\"\naxis = \"{}\"\n[material.from]\nE = {}\nrho = {}\nK_IC = {}\n"
          "[material.to]\nE = {}\nrho = {}\nK_IC = {}\n",
          gradient, axis, E1, rho1, K1, E2, rho2, K2);
    t += fmt::format("[model]\nmicromodulus = \"{}\"\nbond = \"{}\"\nfracture = {}\n", kernel, bond,
                     fracture ? "true" : "false");
    t += "[time]\nend = 1.0\ndt = 1.0e-3\n";
    t += extra;
    return t;
  }
  ExperimentConfig config() const { return load_experiment_text(toml(), "verification.toml"); }
};

std::unique_ptr<Integrator> make_verlet() {
  register_builtin_plugins();
  const auto* info = Registry<Integrator>::instance().find("velocity_verlet");
  REQUIRE(info != nullptr);
  return info->make(default_params(info->params));
}

// `steps` velocity-Verlet steps of size h from t = 0, with the after-step hook as the caller set it
// (cleared afterwards); returns the steps taken.
long run_verlet(System& sys, double h, long steps) {
  auto vv = make_verlet();
  vv->init(sys, 0.0, h);
  vv->advance_to(static_cast<double>(steps) * h);
  sys.set_after_step(nullptr);
  return vv->steps();
}

// Runs a scope on one thread: the integrator tests take thousands of steps on a 400-point plate,
// where OpenMP's barriers cost more than the work (and far more on a loaded machine).
struct SingleThread {
  int saved = omp_get_max_threads();
  SingleThread() { omp_set_num_threads(1); }
  ~SingleThread() { omp_set_num_threads(saved); }
};

double total_energy(const System& s) { return s.kinetic_energy() + s.strain_energy(); }

// The bond i -> j in the family, or -1.
long find_bond(const BondFamily& B, size_t i, size_t j) {
  for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
    if (B.nbr[k] == j) return k;
  return -1;
}

}  // namespace

// =====================================================================================
// 1. Calibration (docs/model.md sec. 2; micromodulus.hpp)
// =====================================================================================

TEST_CASE("calibration: kernel moments M2, M3 match their closed forms (constant 1/3, 1/4; conical 1/12, 1/20)") {
  register_builtin_plugins();
  const auto& reg = Registry<MicromodulusKernel>::instance();
  struct Closed {
    const char* name;
    double m2, m3;
  };
  for (const Closed& c : {Closed{"constant", 1.0 / 3, 1.0 / 4}, Closed{"conical", 1.0 / 12, 1.0 / 20}}) {
    CAPTURE(c.name);
    REQUIRE(reg.contains(c.name));
    const auto k = reg.find(c.name)->make(default_params(reg.find(c.name)->params));
    const KernelMoments m = kernel_moments(*k);
    CHECK(m.m2 == doctest::Approx(c.m2).epsilon(1e-10));
    CHECK(m.m3 == doctest::Approx(c.m3).epsilon(1e-10));
  }
}

TEST_CASE("calibration: c0 = 9E/(pi h d^3), 36E/(pi h d^3); s0 = sqrt(4 pi G0/(9 E d)), sqrt(5 pi G0/(9 E d))") {
  register_builtin_plugins();
  const auto& reg = Registry<MicromodulusKernel>::instance();
  const double E = 7.3e9, G0 = 512.0, h = 0.009;
  for (double d : {1e-3, 2e-3, 4e-3}) {
    CAPTURE(d);
    const auto kc = reg.find("constant")->make({});
    const auto kk = reg.find("conical")->make({});
    const KernelMoments mc = kernel_moments(*kc), mk = kernel_moments(*kk);
    CHECK(micromodulus_c0(mc, E, d, h) == doctest::Approx(9 * E / (kPi * h * d * d * d)).epsilon(1e-10));
    CHECK(micromodulus_c0(mk, E, d, h) == doctest::Approx(36 * E / (kPi * h * d * d * d)).epsilon(1e-10));
    CHECK(critical_stretch(mc, E, G0, d) == doctest::Approx(std::sqrt(4 * kPi * G0 / (9 * E * d))).epsilon(1e-10));
    CHECK(critical_stretch(mk, E, G0, d) == doctest::Approx(std::sqrt(5 * kPi * G0 / (9 * E * d))).epsilon(1e-10));
  }
}

// W of u = s x at a point with a full horizon against the classical E s^2 / (1 - nu), nu = 1/3.
// Every bond then has stretch exactly s, so the ratio measures only the quadrature of the
// horizon integral (one point per cell, partial-volume ramp). Run over every registered kernel.
static double energy_density_ratio(const std::string& kernel, long m) {
  Plate p;
  p.kernel = kernel;
  p.m = m;
  p.dx = 1e-3;
  const int n = static_cast<int>(2 * m + 5);  // the centre point's horizon lies inside
  p.length = p.width = n * p.dx;
  System sys(p.config());
  const double s = 1e-4;
  const double xc = 0.5 * p.length, yc = 0.5 * p.width;
  for (size_t i = 0; i < sys.n(); ++i) {
    sys.u()[2 * i] = s * (sys.points().x[i] - xc);
    sys.u()[2 * i + 1] = s * (sys.points().y[i] - yc);
  }
  std::vector<double> W;
  sys.strain_energy_density(W);
  const size_t c = sys.points().index(n / 2, n / 2);
  return W[c] / (p.E * s * s / (1 - kPoisson2D));
}

TEST_CASE("calibration: PD strain energy density of an isotropic expansion = E s^2/(1 - nu), every kernel") {
  register_builtin_plugins();
  for (const auto& name : Registry<MicromodulusKernel>::instance().names()) {
    CAPTURE(name);
    std::string line = fmt::format("W_PD / (E s^2/(1-nu)), {} kernel, partial volumes:", name);
    double ratio[9] = {};
    for (long m = 2; m <= 8; ++m) line += fmt::format("  m={}: {:.4f}", m, ratio[m] = energy_density_ratio(name, m));
    MESSAGE(line);
    CHECK(ratio[4] == doctest::Approx(1.0).epsilon(0.03));
    CHECK(ratio[8] == doctest::Approx(1.0).epsilon(0.01));
  }
}

// =====================================================================================
// 2. Fracture energy (docs/model.md sec. 2: G0 = 2h int int int (c s0^2 xi / 2) xi dtheta dxi dz)
// =====================================================================================

// Energy per unit length to break every bond crossing the vertical line between two grid
// columns, each bond stretched to its own s0 (work (1/2) c s0^2 |xi| per unit volume squared).
// Sum_i V_i sum_j (1/2) cv_ij s0_ij^2 |xi_ij| over i left of the line and j right of it, for the
// points i of one interior row (every row is the same), divided by that row's share of the line,
// dx * h. Any line position between the same two columns crosses the same bonds.
static double fracture_energy_ratio(const std::string& kernel, long m) {
  Plate p;
  p.kernel = kernel;
  p.m = m;
  p.dx = 1e-3;
  const int nx = static_cast<int>(2 * m + 4), ny = static_cast<int>(2 * m + 3);
  p.length = nx * p.dx;
  p.width = ny * p.dx;
  System sys(p.config());
  const BondFamily& B = sys.bonds();
  const Points& P = sys.points();
  const std::vector<double>& cv = test::bond_array(sys, "micromodulus_volume");
  const std::vector<double>& s0 = test::bond_array(sys, "critical_stretch");
  const double line = (nx / 2) * p.dx;
  const int row = ny / 2;
  double work = 0;
  for (int ci = 0; ci < nx; ++ci) {
    const size_t i = P.index(ci, row);
    if (P.x[i] > line) continue;
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
      if (P.x[B.nbr[k]] > line) work += P.vol[i] * 0.5 * cv[k] * s0[k] * s0[k] * B.len[k];
  }
  return work / (p.dx * P.thickness) / p.G0;
}

TEST_CASE("fracture energy: breaking every bond across a line costs G0 per unit length, every kernel") {
  register_builtin_plugins();
  for (const auto& name : Registry<MicromodulusKernel>::instance().names()) {
    CAPTURE(name);
    std::string line = fmt::format("G_PD / G0 across a grid-aligned line, {} kernel, partial volumes:", name);
    double ratio[9] = {};
    for (long m = 2; m <= 8; ++m) line += fmt::format("  m={}: {:.4f}", m, ratio[m] = fracture_energy_ratio(name, m));
    MESSAGE(line);
    CHECK(ratio[4] == doctest::Approx(1.0).epsilon(0.05));
    CHECK(ratio[8] == doctest::Approx(1.0).epsilon(0.02));
  }
}

// =====================================================================================
// 3. Wave speed (plane stress, nu = 1/3: P-wave modulus E/(1 - nu^2) = 9E/8)
// =====================================================================================

// A step traction over the whole long (bottom) edge of a wide plate: away from the side edges
// the front is plane and the strain uniaxial. Arrival = first time the mean v_y of a short row
// in the middle reaches half the plateau sigma/(rho c) (linear interpolation between steps); the
// speed comes from two depths, which removes the start-up offset at the loaded edge. The run
// stops before the reflection from the top edge or the release from the side edges reaches the
// deeper row. Returns the measured speed / sqrt(9E/(8 rho)).
static double plane_wave_speed_ratio(double dx, long m) {
  Plate p;
  p.length = 0.240;
  p.width = 0.080;
  p.dx = dx;
  p.m = m;
  p.fracture = false;
  const double sigma = 1e6;
  p.extra = fmt::format("[[load]]\nkind = \"traction\"\nedge = \"bottom\"\ntraction = [0.0, {}]\n", sigma);
  System sys(p.config());
  const double c = std::sqrt(9 * p.E / (8 * p.rho));
  const double plateau = sigma / (p.rho * c);
  const Points& P = sys.points();

  const double depth_want[2] = {0.010, 0.045};
  std::vector<uint32_t> probe[2];
  for (int r = 0; r < 2; ++r) {
    const int row = static_cast<int>(depth_want[r] / dx);
    for (int ci = P.nx / 2 - 10; ci < P.nx / 2 + 10; ++ci) probe[r].push_back(static_cast<uint32_t>(P.index(ci, row)));
  }
  const double depth[2] = {P.y[probe[0][0]], P.y[probe[1][0]]};
  // First disturbance from elsewhere at the deeper row: the reflection from the top edge,
  // (2W - y)/c, or the release from the side edges, (L/2 - 10 dx)/c.
  const double t_other = std::min(2 * p.width - depth[1], 0.5 * p.length - 10 * dx) / c;
  const double t_end = 1.3 * depth[1] / c;
  REQUIRE(t_end < 0.9 * t_other);

  const auto arrival = test::half_plateau_arrivals(sys, probe, plateau, t_end);
  REQUIRE(arrival[0] > 0);
  REQUIRE(arrival[1] > 0);
  const double speed = (depth[1] - depth[0]) / (arrival[1] - arrival[0]);
  MESSAGE(fmt::format("plane wave, dx = {} mm, m = {}: half-plateau arrivals {:.3f} us at y = {:.2f} mm, {:.3f} us at "
                      "y = {:.2f} mm; speed {:.1f} m/s vs sqrt(9E/(8 rho)) = {:.1f} m/s, error {:+.2f}%; "
                      "v/(sigma/(rho c)) at the first row at the end: {:.3f}",
                      dx * 1e3, m, arrival[0] * 1e6, depth[0] * 1e3, arrival[1] * 1e6, depth[1] * 1e3, speed, c,
                      100 * (speed / c - 1), test::mean_vy(sys, probe[0]) / plateau));
  return speed / c;
}

TEST_CASE("wave speed: a plane step front travels at sqrt(9E/(8 rho)) (plane stress, nu = 1/3)") {
  CHECK(plane_wave_speed_ratio(1e-3, 4) == doctest::Approx(1.0).epsilon(0.03));
}

// =====================================================================================
// 4. Momentum: bond forces are pairwise and antisymmetric (Silling 2000)
// =====================================================================================

TEST_CASE("momentum: sum_i V_i rho_i a_i = 0 with no load (graded plate, cracks, broken bonds, random u)") {
  // Linear momentum is exact in both precisions (a pair's two forces are one value, negated).
  // Angular momentum needs each force parallel to its deformed bond: exact to double round-off
  // in "double"; in "mixed" the direction is float, so each force's moment is off by up to the
  // float unit round-off 2^-24 = 6e-8 of |x||F|, and the relative sum may be as large as that.
  std::string precision;
  double torque_tol = 0;
  SUBCASE("double") { precision = "double", torque_tol = 1e-13; }
  SUBCASE("mixed") { precision = "mixed", torque_tol = 6e-8; }
  CAPTURE(precision);
  Plate p;
  p.length = 0.030;
  p.width = 0.020;
  p.dx = 1e-3;
  p.m = 3;
  p.gradient = "linear";
  p.bond = "composite_weighted";
  p.extra =
      "[[crack]]\nfrom = [0.015, 0.0]\nto = [0.015, 0.008]\n"
      "[[crack]]\nfrom = [0.004, 0.013]\nto = [0.022, 0.017]\n"
      "[model.bond_based]\nprecision = \"" + precision + "\"\n";
  System sys(p.config());
  REQUIRE(sys.disc().precrack_bonds() > 0);
  const BondFamily& B = sys.bonds();
  std::vector<uint8_t> broken = B.broken;
  // The first crack's tip (15, 8) mm lies on the diagonal bonds of the cells around it, where
  // the crossing test is decided by round-off: a pre-crack must still remove both directions.
  for (size_t k = 0; k < B.size(); ++k) REQUIRE(broken[k] == broken[B.twin[k]]);
  std::mt19937_64 rng(12345);
  // Break one bond in seven by hand, with its twin, as the breaking step does.
  size_t by_hand = 0;
  for (size_t k = 0; k < B.size(); ++k)
    if (!broken[k] && rng() % 7 == 0) {
      for (uint32_t kk : {static_cast<uint32_t>(k), B.twin[k]}) broken[kk] = 1;
      ++by_hand;
    }
  REQUIRE(by_hand > 0);
  sys.set_broken(std::move(broken));
  std::uniform_real_distribution<double> U(-1, 1);
  for (double& u : sys.state().y()) u = 2e-5 * U(rng);  // stretches up to a few percent
  std::vector<double> a(2 * sys.n());
  sys.acceleration(0.0, sys.u(), a.data());
  const Points& P = sys.points();
  double fx = 0, fy = 0, scale = 0, torque = 0, tscale = 0;
  for (size_t i = 0; i < sys.n(); ++i) {
    const double m = P.vol[i] * P.rho[i];
    const double ax = m * a[2 * i], ay = m * a[2 * i + 1];
    fx += ax;
    fy += ay;
    scale += std::hypot(ax, ay);
    const double X = P.x[i] + sys.u()[2 * i], Y = P.y[i] + sys.u()[2 * i + 1];
    torque += X * ay - Y * ax;  // central forces along the deformed bond: angular momentum too
    tscale += std::hypot(X, Y) * std::hypot(ax, ay);
  }
  MESSAGE(fmt::format("momentum ({}): |sum F| / sum |F| = {:.2e}, |sum x x F| / sum |x||F| = {:.2e}", precision,
                      std::hypot(fx, fy) / scale, std::abs(torque) / tscale));
  REQUIRE(scale > 0);
  CHECK(std::hypot(fx, fy) <= 1e-13 * scale);
  CHECK(std::abs(torque) <= torque_tol * tscale);
}

// =====================================================================================
// 5. Breaking (docs/model.md sec. 2: a bond breaks irreversibly when s > s0)
// =====================================================================================

TEST_CASE("breaking: no bond breaks below s0; a bond just above s0 breaks with its twin, once, for ever") {
  Plate p;
  p.length = p.width = 0.011;
  p.dx = 1e-3;
  p.m = 3;
  System sys(p.config());
  const BondFamily& B = sys.bonds();
  const Points& P = sys.points();
  const std::vector<double>& s0s = test::bond_array(sys, "critical_stretch");
  const std::vector<double>& kf = test::bond_array(sys, "force_constant");
  const double s0 = s0s[0];
  for (double s : s0s) REQUIRE(s == doctest::Approx(s0).epsilon(1e-14));  // homogeneous

  SUBCASE("a uniform expansion just below s0 breaks nothing, just above it breaks every bond") {
    for (double f : {1 - 1e-6, 1 + 1e-6}) {
      for (size_t i = 0; i < sys.n(); ++i) {
        sys.u()[2 * i] = f * s0 * P.x[i];
        sys.u()[2 * i + 1] = f * s0 * P.y[i];
      }
      const size_t nb = sys.break_bonds(0.0, sys.u());
      CHECK(nb == (f < 1 ? 0u : B.size()));
    }
  }

  SUBCASE("one nearest-neighbour bond stretched past s0") {
    // Pull q away from its neighbour p along the bond: the p-q bond (length dx, parallel to the
    // pull) has the largest stretch of all, so it alone can break.
    const size_t pi = P.index(5, 5), qi = P.index(6, 5);
    const long k = find_bond(B, pi, qi);
    REQUIRE(k >= 0);
    const uint32_t kt = B.twin[k];
    REQUIRE(B.nbr[kt] == pi);
    const double len = B.len[k];
    auto pull = [&](double stretch) {
      std::fill(sys.state().y().begin(), sys.state().y().end(), 0.0);
      sys.u()[2 * qi] = stretch * len;
    };
    std::vector<double> a(2 * sys.n());

    pull((1 - 1e-6) * s0);
    CHECK(sys.break_bonds(0.0, sys.u()) == 0);
    sys.acceleration(0.0, sys.u(), a.data());
    const double a_before = std::abs(a[2 * pi]);
    REQUIRE(a_before > 0);

    pull((1 + 1e-6) * s0);
    CHECK(sys.break_bonds(1.0, sys.u()) == 2);  // i -> j and j -> i
    CHECK(B.broken[k] == 1);
    CHECK(B.broken[kt] == 1);
    CHECK(kf[k] == 0.0);
    CHECK(kf[kt] == 0.0);
    CHECK(sys.counters().broken_directed == 2);
    size_t nbroken = 0;
    for (uint8_t b : B.broken) nbroken += b;
    CHECK(nbroken == 2);
    CHECK(sys.break_bonds(2.0, sys.u()) == 0);  // once
    CHECK(sys.counters().broken_directed == 2);

    pull(-0.5 * s0);  // compressed: a broken bond stays broken and carries nothing
    CHECK(sys.break_bonds(3.0, sys.u()) == 0);
    CHECK(B.broken[k] == 1);
    CHECK(B.broken[kt] == 1);
    sys.acceleration(3.0, sys.u(), a.data());
    CHECK(std::abs(a[2 * pi]) <= 1e-9 * a_before);
    pull(0.0);
    CHECK(sys.break_bonds(4.0, sys.u()) == 0);
    CHECK(B.broken[k] == 1);
    CHECK(sys.counters().broken_directed == 2);
  }
}

// =====================================================================================
// 6. Pre-cracks: a bond is removed iff its reference segment crosses (or touches) the crack
// =====================================================================================

// An independent crossing test: solve p + t (q - p) = a + r (b - a); the bond crosses when
// t is strictly inside (0, 1) and r in [0, 1].
static bool crosses(double px, double py, double qx, double qy, double ax, double ay, double bx, double by) {
  const double ux = qx - px, uy = qy - py, wx = bx - ax, wy = by - ay;
  const double den = ux * wy - uy * wx;
  if (den == 0) return false;  // parallel
  const double t = ((ax - px) * wy - (ay - py) * wx) / den;
  const double r = ((ax - px) * uy - (ay - py) * ux) / den;
  return t > 0 && t < 1 && r >= 0 && r <= 1;
}

static std::set<std::pair<uint32_t, uint32_t>> removed(const System& s) {
  std::set<std::pair<uint32_t, uint32_t>> out;
  for (size_t i = 0; i < s.n(); ++i)
    for (uint32_t k = s.bonds().offset[i]; k < s.bonds().offset[i + 1]; ++k)
      if (s.bonds().broken[k]) out.insert({static_cast<uint32_t>(i), s.bonds().nbr[k]});
  return out;
}

// An 8 x 8 plate of unit spacing (points at half-integers), m = 2, no partial volumes: bond
// counts across a line can be done by hand.
static Plate unit_grid_8x8() {
  Plate p;
  p.length = p.width = 8.0;
  p.dx = 1.0;
  p.m = 2;
  p.partial_volume = false;
  p.E = 1.0, p.rho = 1.0, p.G0 = 1.0;
  return p;
}

TEST_CASE("pre-cracks: an 8 x 8 grid, m = 2, crack x = 4 from y = 0 to 4 removes 40 directed bonds (hand count)") {
  // Points at half-integers, bonds up to length 2 (no partial volumes). Bonds across x = 4 below
  // y = 4: per row, (3.5 -> 4.5), (2.5 -> 4.5), (3.5 -> 5.5): 4 rows x 3 = 12 pairs; diagonals
  // (3.5, r + 0.5) <-> (4.5, r + 1.5) and the mirror, crossing at y = r + 1 for r = 0..3:
  // 4 x 2 = 8 pairs (the two at y = 4 touch the tip and count). 20 pairs = 40 directed bonds.
  Plate p = unit_grid_8x8();
  p.extra = "[[crack]]\nfrom = [4.0, 0.0]\nto = [4.0, 4.0]\n";
  System sys(p.config());
  CHECK(sys.n() == 64);
  CHECK(sys.disc().precrack_bonds() == 40);
  std::set<std::pair<uint32_t, uint32_t>> expect;
  const Points& P = sys.points();
  for (size_t i = 0; i < sys.n(); ++i)
    for (size_t j = 0; j < sys.n(); ++j) {
      const double ex = P.x[j] - P.x[i], ey = P.y[j] - P.y[i];
      if (i == j || ex * ex + ey * ey > 4.0) continue;
      if ((P.x[i] - 4) * (P.x[j] - 4) >= 0) continue;
      const double yc = P.y[i] + (4 - P.x[i]) * ey / ex;  // where the bond meets x = 4
      if (yc >= 0 && yc <= 4) expect.insert({static_cast<uint32_t>(i), static_cast<uint32_t>(j)});
    }
  CHECK(expect.size() == 40);
  CHECK(removed(sys) == expect);
}

TEST_CASE("breaking: two points brought onto each other give finite forces, zero from a broken bond (mixed, every ISA)") {
  // Fragments fly without contact, so bonded and broken pairs can meet: the float stretch
  // |e|^2 = |xi|^2 + d then rounds to 0 or below, and 0 * NaN used to poison even a broken bond's
  // (kf = 0) force (a heavy-damage run went NaN in mixed precision, not in double). A coincident
  // intact pair has no force direction: any finite force is acceptable; a broken pair must give 0.
  for (const char* simd : {"scalar", "avx2", "avx512"}) {
    CAPTURE(simd);
    Plate p;
    p.length = p.width = 0.010;
    p.dx = 1e-3;
    p.m = 3;
    p.extra = fmt::format("[model.bond_based]\nprecision = \"mixed\"\nsimd = \"{}\"\n", simd);
    std::optional<System> sys;
    try {
      sys.emplace(p.config());
    } catch (const InputError&) {
      MESSAGE(simd << ": not on this CPU, skipped");
      continue;
    }
    const Points& P = sys->points();
    const BondFamily& B = sys->bonds();
    const uint32_t i = 44, k0 = B.offset[i], j = B.nbr[k0];  // an interior point and its first neighbour
    std::vector<double> a(2 * sys->n());
    for (const bool broken : {false, true}) {
      CAPTURE(broken);
      if (broken) {
        std::vector<uint8_t> cut = B.broken;
        for (uint32_t kk : {k0, B.twin[k0]}) cut[kk] = 1;
        sys->set_broken(std::move(cut));
      }
      std::fill(sys->state().y().begin(), sys->state().y().end(), 0.0);
      sys->u()[2 * j] = P.x[i] - P.x[j];  // j sits exactly on i
      sys->u()[2 * j + 1] = P.y[i] - P.y[j];
      sys->acceleration(0.0, sys->u(), a.data());
      for (double v : a) REQUIRE(std::isfinite(v));
      if (broken) {
        // Only the pair (i, j) is on top of each other: with it broken, i's force is that of its
        // other bonds, the same as with j moved by a hair instead.
        std::vector<double> b(2 * sys->n());
        sys->u()[2 * j] *= 1 - 1e-3;
        sys->acceleration(0.0, sys->u(), b.data());
        CHECK(a[2 * i] == doctest::Approx(b[2 * i]).epsilon(1e-5));
        CHECK(a[2 * i + 1] == doctest::Approx(b[2 * i + 1]).epsilon(1e-5));
      }
    }
  }
}

TEST_CASE("pre-cracks: a crack exactly through a column of points cuts as many bonds as one between columns") {
  // Points at half-integers. A crack on x = 3.5 runs through a column of points: with a strict
  // side test that column kept every bond (found by the validation suite at dx = 0.4 mm, where
  // x = 91 mm is a grid column). Half-open sides put the column on one side, so the cut set is a
  // translate of the one of a crack between columns (x = 3 or x = 4). The cracks cross the whole
  // plate (y = 0 to 8), so that no bond meets a crack end, where touching rules differ. Hand
  // count for x = 4, bonds up to length 2: per row (3.5 -> 4.5), (2.5 -> 4.5), (3.5 -> 5.5), 8 rows
  // x 3 = 24 pairs; diagonals (3.5, r + 0.5) <-> (4.5, r + 1.5) and the mirror, r = 0..6: 14 pairs.
  // 38 pairs = 76 directed bonds.
  Plate p = unit_grid_8x8();
  const auto cut = [&](double x) {
    Plate q = p;
    q.extra = fmt::format("[[crack]]\nfrom = [{0}, 0.0]\nto = [{0}, 8.0]\n", x);
    System sys(q.config());
    const BondFamily& B = sys.bonds();
    for (size_t k = 0; k < B.size(); ++k) REQUIRE(B.broken[k] == B.broken[B.twin[k]]);
    return sys.disc().precrack_bonds();
  };
  CHECK(cut(4.0) == 76);
  CHECK(cut(3.0) == 76);
  CHECK(cut(3.5) == 76);
}

TEST_CASE("pre-cracks: oblique and intersecting cracks remove exactly the crossing bonds (independent test)") {
  Plate p;
  p.length = 12.0;
  p.width = 10.0;
  p.dx = 1.0;
  p.m = 3;
  p.partial_volume = true;
  p.E = 1.0, p.rho = 1.0, p.G0 = 1.0;
  // Ends off every bond line, so that the answer does not hang on round-off (the touching rule
  // is checked with exact numbers in the hand count above).
  const double c[2][4] = {{1.33, 2.21, 9.13, 7.71}, {2.07, 8.31, 10.41, 1.17}};
  for (const auto& s : c)
    p.extra += fmt::format("[[crack]]\nfrom = [{}, {}]\nto = [{}, {}]\n", s[0], s[1], s[2], s[3]);
  System sys(p.config());
  std::set<std::pair<uint32_t, uint32_t>> expect;
  const Points& P = sys.points();
  const BondFamily& B = sys.bonds();
  for (size_t i = 0; i < sys.n(); ++i)
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      const uint32_t j = B.nbr[k];
      for (const auto& s : c)
        if (crosses(P.x[i], P.y[i], P.x[j], P.y[j], s[0], s[1], s[2], s[3])) expect.insert({static_cast<uint32_t>(i), j});
    }
  REQUIRE(!expect.empty());
  CHECK(sys.disc().precrack_bonds() == expect.size());  // a bond across both cracks counts once
  CHECK(removed(sys) == expect);
  for (size_t k = 0; k < B.size(); ++k) CHECK(B.broken[k] == B.broken[B.twin[k]]);
  const std::vector<double>& kf = test::bond_array(sys, "force_constant");
  for (size_t k = 0; k < B.size(); ++k)
    if (B.broken[k]) CHECK(kf[k] == 0.0);
}

// =====================================================================================
// 7. Gradient laws and bond rules (docs/model.md sec. 4, 5), over every registered plugin
// =====================================================================================

TEST_CASE("gradient laws: every registered law hits both end values and is monotone between them") {
  register_builtin_plugins();
  // Laws that ignore the `to` end by design (no gradient); each must still be constant.
  const std::set<std::string> ungraded = {"homogeneous"};
  const auto& reg = Registry<GradientLaw>::instance();
  REQUIRE(reg.names().size() >= 4);
  for (const char* required : {"homogeneous", "linear", "exponential", "trigonometric"}) CHECK(reg.contains(required));
  const std::pair<double, double> ends[] = {{3.811e9, 11.13e9}, {10e9, 4e9}, {948, 1812}, {2.2e6, 1.4e6}, {5.0, 5.0}};
  for (const auto& [name, info] : reg.entries()) {
    CAPTURE(name);
    const auto law = info.make(default_params(info.params));
    for (const auto& [a, b] : ends) {
      CAPTURE(a);
      CAPTURE(b);
      const bool graded = !ungraded.count(name);
      const double hi_end = graded ? b : a;
      CHECK(law->value(a, b, 0.0) == doctest::Approx(a).epsilon(1e-12));
      CHECK(law->value(a, b, 1.0) == doctest::Approx(hi_end).epsilon(1e-12));
      const int N = 200;
      double prev = law->value(a, b, 0.0);
      for (int k = 1; k <= N; ++k) {
        const double v = law->value(a, b, static_cast<double>(k) / N);
        CHECK(std::isfinite(v));
        CHECK(v > 0);
        // Monotone from a to hi_end (constant when they are equal), allowing round-off.
        const double tol = 1e-12 * std::max(std::abs(a), std::abs(b));
        if (hi_end >= a) CHECK(v >= prev - tol);
        if (hi_end <= a) CHECK(v <= prev + tol);
        prev = v;
      }
    }
  }
}

TEST_CASE("gradient laws: the plate's material field follows the law along its axis (exponential eqs. 22-24)") {
  Plate p;
  p.length = 0.050;
  p.width = 0.025;
  p.dx = 1e-3;
  p.m = 3;
  p.gradient = "exponential";
  System sys(p.config());
  const Points& P = sys.points();
  for (size_t i = 0; i < sys.n(); ++i) {
    const double t = P.y[i] / p.width;
    const double E = p.E1 * std::exp(std::log(p.E2 / p.E1) * t);
    const double K = p.K1 * std::exp(std::log(p.K2 / p.K1) * t);
    CHECK(P.E[i] == doctest::Approx(E).epsilon(1e-12));
    CHECK(P.rho[i] == doctest::Approx(p.rho1 * std::exp(std::log(p.rho2 / p.rho1) * t)).epsilon(1e-12));
    CHECK(P.G0[i] == doctest::Approx(K * K / E).epsilon(1e-12));  // G0 = K_IC^2 / E, plane stress
  }
}

// The trigonometric law's readings of the damaged eqs. 25-27 (models/gradient/trigonometric.cpp):
// P(t) = (P0+P1)/2 + s (P0-P1)/2 g(k pi u + phase), u = t or 1 - t.
namespace {
std::unique_ptr<GradientLaw> make_trigonometric(const std::string& function, double argument, double phase,
                                                const std::string& sign, const std::string& origin) {
  register_builtin_plugins();
  const auto* info = Registry<GradientLaw>::instance().find("trigonometric");
  REQUIRE(info != nullptr);
  ParamValues p = default_params(info->params);
  p.strings["function"] = function;
  p.numbers["argument"] = argument;
  p.numbers["phase"] = phase;
  p.strings["sign"] = sign;
  p.strings["origin"] = origin;
  return info->make(p);
}
}  // namespace

TEST_CASE("gradient laws: trigonometric with default parameters is (P0+P1)/2 + (P0-P1)/2 cos(pi t) to the last bit") {
  register_builtin_plugins();
  const auto* info = Registry<GradientLaw>::instance().find("trigonometric");
  REQUIRE(info != nullptr);
  const auto dflt = info->make(default_params(info->params));
  const std::pair<double, double> ends[] = {{10e9, 4e9}, {1750, 1175}, {2.2e6, 1.4e6}, {3.811e9, 11.13e9}};
  for (const auto& [a, b] : ends)
    for (int k = 0; k <= 1000; ++k) {
      const double t = k / 1000.0;
      // The law as the plugin evaluated it before its parameters existed (results must not move).
      const double before = 0.5 * (a + b) + 0.5 * (a - b) * std::cos(std::numbers::pi * t);
      CAPTURE(t);
      CHECK(dflt->value(a, b, t) == before);
    }
  // The defaults spelt out are the defaults.
  const auto spelt = make_trigonometric("cos", 1.0, 0.0, "+", "from");
  for (int k = 0; k <= 100; ++k) CHECK(spelt->value(10e9, 4e9, k / 100.0) == dflt->value(10e9, 4e9, k / 100.0));
}

TEST_CASE("gradient laws: each trigonometric reading of eqs. 25-27 at t = 0, 1/3, 1 against its closed form") {
  // Closed forms at t = 0, 1/3, 1 of the factor s g(k pi u + phase) (exact trigonometric values:
  // cos(pi/3) = sin(pi/6) = 1/2, sin(pi/3) = cos(pi/6) = sqrt(3)/2, cos(2 pi/3) = -1/2), and whether
  // the reading gives Table 2's ends (P0 at t = 0 and P1 at t = 1, i.e. factor +1 then -1).
  const double r3 = std::sqrt(3.0) / 2;
  struct Reading {
    const char* what;
    const char* function;
    double argument, phase;
    const char* sign;
    const char* origin;
    double f0, f13, f1;
    bool meets_ends;
  };
  const Reading readings[] = {
      {"cos(pi t) (default)", "cos", 1.0, 0.0, "+", "from", 1.0, 0.5, -1.0, true},
      {"sin(pi t + pi/2)", "sin", 1.0, kPi / 2, "+", "from", 1.0, 0.5, -1.0, true},
      {"-cos(pi t)", "cos", 1.0, 0.0, "-", "from", -1.0, -0.5, 1.0, false},
      {"cos(pi (1 - t))", "cos", 1.0, 0.0, "+", "to", -1.0, -0.5, 1.0, false},
      {"-cos(pi (1 - t)) = cos(pi t)", "cos", 1.0, 0.0, "-", "to", 1.0, 0.5, -1.0, true},
      {"sin(pi t) (as printed)", "sin", 1.0, 0.0, "+", "from", 0.0, r3, 0.0, false},
      {"-sin(pi t)", "sin", 1.0, 0.0, "-", "from", 0.0, -r3, 0.0, false},
      {"sin(pi (1 - t))", "sin", 1.0, 0.0, "+", "to", 0.0, r3, 0.0, false},
      {"sin(pi t / 2)", "sin", 0.5, 0.0, "+", "from", 0.0, 0.5, 1.0, false},
      {"-sin(pi t / 2)", "sin", 0.5, 0.0, "-", "from", 0.0, -0.5, -1.0, false},
      {"sin(pi (1 - t) / 2)", "sin", 0.5, 0.0, "+", "to", 1.0, r3, 0.0, false},
      {"-sin(pi (1 - t) / 2)", "sin", 0.5, 0.0, "-", "to", -1.0, -r3, 0.0, false},
      {"cos(pi t / 2)", "cos", 0.5, 0.0, "+", "from", 1.0, r3, 0.0, false},
  };
  // Table 2's ends (E, rho, K_IC: stiff cracked edge first); for K_IC the law is
  // 1.8e6 + 0.4e6 factor, the 1.8 and 0.4 of eq. 27.
  const std::pair<double, double> ends[] = {{10e9, 4e9}, {1750, 1175}, {2.2e6, 1.4e6}};
  for (const auto& r : readings) {
    CAPTURE(r.what);
    const auto law = make_trigonometric(r.function, r.argument, r.phase, r.sign, r.origin);
    for (const auto& [a, b] : ends) {
      CAPTURE(a);
      const double mean = 0.5 * (a + b), half = 0.5 * (a - b);
      CHECK(law->value(a, b, 0.0) == doctest::Approx(mean + half * r.f0).epsilon(1e-14));
      CHECK(law->value(a, b, 1.0 / 3.0) == doctest::Approx(mean + half * r.f13).epsilon(1e-14));
      CHECK(law->value(a, b, 1.0) == doctest::Approx(mean + half * r.f1).epsilon(1e-14));
      const bool meets = std::abs(law->value(a, b, 0.0) - a) <= 1e-12 * a && std::abs(law->value(a, b, 1.0) - b) <= 1e-12 * a;
      CHECK(meets == r.meets_ends);
    }
  }
  // K_IC as eq. 27 writes it: 1.8e6 + 0.4e6 cos(pi/3) = 2.0e6 at t = 1/3 in the default reading.
  CHECK(make_trigonometric("cos", 1.0, 0.0, "+", "from")->value(2.2e6, 1.4e6, 1.0 / 3.0) ==
        doctest::Approx(2.0e6).epsilon(1e-14));
}

TEST_CASE("gradient laws: trigonometric readings through an experiment file: the plate gets P(y), bad values are refused") {
  Plate p;
  p.length = 0.010;
  p.width = 0.006;
  p.dx = 1e-3;
  p.m = 3;
  p.fracture = false;
  p.gradient = "trigonometric";
  SUBCASE("function = \"sin\": E(y) = (E1+E2)/2 + (E1-E2)/2 sin(pi y/W) at every point") {
    p.extra = "[material.trigonometric]\nfunction = \"sin\"\n";
    System sys(p.config());
    for (size_t i = 0; i < sys.n(); ++i) {
      const double t = sys.points().y[i] / p.width;
      CHECK(sys.points().E[i] == doctest::Approx(7e9 + 3e9 * std::sin(kPi * t)).epsilon(1e-14));
      CHECK(sys.points().rho[i] == doctest::Approx(1462.5 + 287.5 * std::sin(kPi * t)).epsilon(1e-14));
      const double K = 1.8e6 + 0.4e6 * std::sin(kPi * t);
      CHECK(sys.points().G0[i] == doctest::Approx(K * K / sys.points().E[i]).epsilon(1e-12));  // G0 = K_IC^2 / E
    }
  }
  auto refused = [&](const std::string& table, const std::string& key) {
    p.extra = "[material.trigonometric]\n" + table + "\n";
    try {
      System sys(p.config());
      FAIL("accepted: " << table);
    } catch (const InputError& e) {
      const std::string w = e.what();
      CAPTURE(w);
      CHECK(e.key() == key);
      CHECK(w.find('\n') == std::string::npos);
    }
  };
  SUBCASE("a function other than cos or sin") { refused("function = \"tan\"", "material.trigonometric.function"); }
  SUBCASE("argument = 0") { refused("argument = 0.0", "material.trigonometric.argument"); }
  SUBCASE("a sign other than + or -") { refused("sign = \"plus\"", "material.trigonometric.sign"); }
  SUBCASE("an origin other than from or to") { refused("origin = \"bottom\"", "material.trigonometric.origin"); }
}

TEST_CASE("bond rules: every registered rule is symmetric in A and B, lies between them, and reduces to the point value") {
  register_builtin_plugins();
  const auto& reg = Registry<BondRule>::instance();
  for (const char* required : {"average", "composite_weighted", "harmonic", "midpoint"}) CHECK(reg.contains(required));
  const MaterialProps pts[] = {{3.811e9, 948, 1157.0}, {11.13e9, 1812, 1164.4}, {10e9, 1750, 484.0},
                               {4e9, 1175, 490.0}, {7e9, 1400, 20.0}};
  auto mid_of = [](const MaterialProps& a, const MaterialProps& b) {
    return MaterialProps{0.5 * (a.E + b.E), 0.5 * (a.rho + b.rho), 0.5 * (a.G0 + b.G0)};
  };
  for (const auto& [name, info] : reg.entries()) {
    CAPTURE(name);
    const auto rule = info.make(default_params(info.params));
    for (const auto& a : pts)
      for (const auto& b : pts) {
        const MaterialProps m = mid_of(a, b);
        const BondProps ab = rule->combine(a, b, m), ba = rule->combine(b, a, m);
        CHECK(ab.E == doctest::Approx(ba.E).epsilon(1e-14));
        CHECK(ab.G0 == doctest::Approx(ba.G0).epsilon(1e-14));
        CHECK(ab.E >= std::min(a.E, b.E) * (1 - 1e-14));
        CHECK(ab.E <= std::max(a.E, b.E) * (1 + 1e-14));
        CHECK(ab.G0 >= std::min(a.G0, b.G0) * (1 - 1e-14));
        CHECK(ab.G0 <= std::max(a.G0, b.G0) * (1 + 1e-14));
      }
    for (const auto& a : pts) {
      const BondProps aa = rule->combine(a, a, a);
      CHECK(aa.E == doctest::Approx(a.E).epsilon(1e-14));
      CHECK(aa.G0 == doctest::Approx(a.G0).epsilon(1e-14));
    }
  }
}

TEST_CASE("bond rules: twin bonds carry identical constants in a graded plate, for every rule") {
  register_builtin_plugins();
  for (const auto& name : Registry<BondRule>::instance().names()) {
    CAPTURE(name);
    Plate p;
    p.length = 0.012;
    p.width = 0.010;
    p.dx = 1e-3;
    p.m = 3;
    p.gradient = "trigonometric";
    p.bond = name;
    System sys(p.config());
    const BondFamily& B = sys.bonds();
    const std::vector<double>& cv = test::bond_array(sys, "micromodulus_volume");
    const std::vector<double>& s0 = test::bond_array(sys, "critical_stretch");
    const std::vector<double>& rc2 = test::bond_array(sys, "break_radius_squared");
    for (size_t k = 0; k < B.size(); ++k) {
      const uint32_t t = B.twin[k];
      REQUIRE(B.twin[t] == k);
      CHECK(cv[k] == cv[t]);  // equal volumes: c beta V_j = c beta V_i
      CHECK(s0[k] == s0[t]);
      CHECK(rc2[k] == rc2[t]);
    }
  }
}

// =====================================================================================
// 8. Velocity Verlet: energy and the stable step (Silling & Askari 2005)
// =====================================================================================

namespace {
// A small free plate for the integrator tests: 20 x 20 points, homogeneous, no fracture.
ExperimentConfig free_plate() {
  Plate p;
  p.length = p.width = 0.020;
  p.dx = 1e-3;
  p.m = 3;
  p.fracture = false;
  return p.config();
}

// Energy of a run with step `dt` from the current state; returns max |E - E0| / E0 over the run
// (and sets `blew` when the energy exceeds 1e8 E0 or stops being finite).
double run_energy(System& sys, double dt, long steps, bool* blew) {
  const double e0 = total_energy(sys);
  double worst = 0;
  bool over = false;
  sys.set_after_step([&](long, double, const double*, const double*) {
    if (over) return;
    const double e = total_energy(sys);
    if (!std::isfinite(e) || e > 1e8 * e0) {
      over = true;
      return;
    }
    worst = std::max(worst, std::abs(e - e0) / e0);
  });
  auto vv = make_verlet();
  vv->init(sys, 0.0, dt);
  // Stop early once blown up: advance in chunks.
  for (long done = 0; done < steps && !over; done += 100) vv->advance_to(static_cast<double>(std::min(steps, done + 100)) * dt);
  sys.set_after_step(nullptr);
  if (blew) *blew = over;
  return worst;
}

void random_small_field(System& sys, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  std::fill(sys.state().y().begin(), sys.state().y().end(), 0.0);
  for (size_t k = 0; k < 2 * sys.n(); ++k) sys.u()[k] = 1e-9 * U(rng);  // linear regime
}
}  // namespace

TEST_CASE("velocity Verlet: free vibration conserves energy over 10000 steps at half the stable step") {
  // Velocity Verlet is symplectic: it conserves no energy exactly, but for a linear system it
  // conserves the modified energy H~ = KE + SE - (h^2/8) sum_i m_i |a_i|^2 (mode by mode,
  // v^2/2 + w^2 x^2/2 (1 - (w h)^2/4)), so the plain energy KE + SE oscillates by about
  // (w h)^2/4 of each mode's share and does not drift. On this 20 x 20 plate the lowest
  // non-rigid mode has w h = 0.051 at h = stable_dt/2 (eigenvalues of the same operator,
  // computed separately): (w h)^2/4 = 6.5e-4, so no deformation at all keeps KE + SE within 1e-4
  // at this step. The checks: H~ within 1e-4 (small stretches, so the operator is linear to that
  // order), and the plain energy's oscillation does not grow from the first to the last 1000 steps.
  SingleThread one;
  System sys(free_plate());
  const Points& P = sys.points();
  const double L = P.nx * P.dx, W = P.ny * P.dx;
  // A smooth field of a few low modes with fixed pseudo-random amplitudes (stretches ~1e-4).
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  double amp[2][3][3];
  for (auto& c : amp)
    for (auto& r : c)
      for (double& a : r) a = U(rng);
  for (size_t i = 0; i < sys.n(); ++i)
    for (int comp = 0; comp < 2; ++comp) {
      double s = 0;
      for (int kx = 0; kx < 3; ++kx)
        for (int ky = 0; ky < 3; ++ky)
          s += amp[comp][kx][ky] * std::cos(kPi * (kx + 0.5 * comp) * P.x[i] / L) *
               std::cos(kPi * (ky + 0.5 * (1 - comp)) * P.y[i] / W);
      sys.u()[2 * i + comp] = 1e-4 * P.dx * s;
    }
  const double h = 0.5 * sys.stable_dt();
  const long steps = 10000;
  std::vector<double> a(2 * sys.n());
  auto energies = [&](double* plain, double* modified) {
    sys.acceleration(0.0, sys.u(), a.data());
    double aa = 0;
    for (size_t i = 0; i < sys.n(); ++i)
      aa += P.rho[i] * P.vol[i] * (a[2 * i] * a[2 * i] + a[2 * i + 1] * a[2 * i + 1]);
    *plain = total_energy(sys);
    *modified = *plain - h * h / 8 * aa;
  };
  double e0 = 0, m0 = 0;
  energies(&e0, &m0);
  double worst_plain = 0, worst_mod = 0, first = 0, last = 0;
  sys.set_after_step([&](long step, double, const double*, const double*) {
    double e = 0, m = 0;
    energies(&e, &m);
    const double dp = std::abs(e - e0) / e0, dm = std::abs(m - m0) / m0;
    worst_plain = std::max(worst_plain, dp);
    worst_mod = std::max(worst_mod, dm);
    if (step <= 1000) first = std::max(first, dp);
    if (step > steps - 1000) last = std::max(last, dp);
  });
  CHECK(run_verlet(sys, h, steps) == steps);
  MESSAGE(fmt::format("velocity Verlet, 20 x 20 plate, h = stable_dt/2 = {:.4g} s, {} steps: max |H~ - H~0|/H~0 = {:.2e}; "
                      "plain KE + SE: max deviation {:.2e} (first 1000 steps {:.2e}, last 1000 steps {:.2e})",
                      h, steps, worst_mod, worst_plain, first, last));
  CHECK(worst_mod < 1e-4);
  CHECK(last <= 1.5 * first);  // bounded oscillation, no drift
}

TEST_CASE("velocity Verlet: the Silling-Askari step is stable, and the run blows up just beyond omega_max dt = 2") {
  SingleThread one;
  System sys(free_plate());
  const double dt0 = sys.stable_dt();
  const long steps = 2000;
  auto blows = [&](double mult) {
    random_small_field(sys, 99);
    bool blew = false;
    run_energy(sys, mult * dt0, steps, &blew);
    return blew;
  };
  // The estimate itself: bounded energy from a field that excites every mode.
  random_small_field(sys, 99);
  bool blew = false;
  const double excursion = run_energy(sys, dt0, steps, &blew);
  CHECK_FALSE(blew);
  CHECK(excursion < 10.0);  // Verlet's energy oscillates but stays bounded

  // Bisect the multiple of the estimate at which the run blows up.
  double lo = 1.0, hi = 4.0;
  REQUIRE(blows(hi));
  while (hi - lo > 2e-3) {
    const double mid = 0.5 * (lo + hi);
    (blows(mid) ? hi : lo) = mid;
  }
  // Linear theory: Verlet is stable while omega_max dt < 2; omega_max^2 by power iteration on the
  // (linearised, homogeneous-density) operator u -> -a(u).
  std::vector<double> x(2 * sys.n()), a(2 * sys.n());
  {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(-1, 1);
    for (double& e : x) e = U(rng);
  }
  double lambda = 0;
  for (int it = 0; it < 400; ++it) {
    double nx = 0;
    for (double e : x) nx += e * e;
    nx = std::sqrt(nx);
    // RMS displacement 1e-9 m: stretches ~1e-6, linear to that order, far above round-off.
    const double scale = 1e-9 * std::sqrt(static_cast<double>(x.size())) / nx;
    for (size_t k = 0; k < x.size(); ++k) sys.u()[k] = scale * x[k];
    sys.acceleration(0.0, sys.u(), a.data());
    double ua = 0, uu = 0;
    for (size_t k = 0; k < x.size(); ++k) ua -= sys.u()[k] * a[k], uu += sys.u()[k] * sys.u()[k];
    lambda = ua / uu;  // Rayleigh quotient (symmetric: equal masses)
    for (size_t k = 0; k < x.size(); ++k) x[k] = -a[k];
  }
  const double predicted = 2.0 / std::sqrt(lambda) / dt0;
  MESSAGE(fmt::format("stable step: estimate {:.4g} s; runs blow up from {:.3f} x the estimate (bisection, {} steps); "
                      "linear theory 2/omega_max = {:.3f} x", dt0, hi, steps, predicted));
  CHECK(hi > 1.0);
  CHECK(hi < 3.0);
  CHECK(hi == doctest::Approx(predicted).epsilon(0.02));
  CHECK(blows(1.05 * hi));
  CHECK_FALSE(blows(0.95 * lo));
}

// =====================================================================================
// 9. Neighbour search: the cell list against brute force
// =====================================================================================

TEST_CASE("neighbours: cell_list_families equals brute_force_families on random points and on grids") {
  auto same = [](const std::vector<double>& x, const std::vector<double>& y, double r) {
    const Families a = cell_list_families(x, y, r), b = brute_force_families(x, y, r);
    CHECK(a.offset == b.offset);
    CHECK(a.nbr == b.nbr);
    return b.nbr.size();
  };
  std::mt19937_64 rng(2024);
  SUBCASE("random points") {
    std::uniform_real_distribution<double> U(0, 1);
    for (int trial = 0; trial < 4; ++trial) {
      std::vector<double> x(1500), y(1500);
      for (size_t i = 0; i < x.size(); ++i) x[i] = 0.3 * U(rng) - 0.1, y[i] = 0.1 * U(rng) + 2.0;
      for (double r : {0.004, 0.011, 0.05, 0.5}) {
        CAPTURE(r);
        same(x, y, r);
      }
    }
  }
  SUBCASE("a grid, radius at exactly m spacings (neighbours on the cell boundaries)") {
    const double dx = 0.5e-3;
    std::vector<double> x, y;
    for (int j = 0; j < 23; ++j)
      for (int i = 0; i < 41; ++i) x.push_back((i + 0.5) * dx), y.push_back((j + 0.5) * dx);
    for (double m : {1.0, 2.0, 3.0, 4.0, 4.5}) {
      CAPTURE(m);
      CHECK(same(x, y, search_radius(m * dx, dx, false)) > 0);
      same(x, y, search_radius(m * dx, dx, true));
      same(x, y, m * dx);
    }
  }
  SUBCASE("degenerate sets: one point, a line of points, coincident points") {
    same({0.1}, {0.2}, 0.01);
    std::vector<double> x, y;
    for (int i = 0; i < 50; ++i) x.push_back(i * 0.01), y.push_back(1.0);
    same(x, y, 0.025);
    same(y, x, 0.025);
    std::vector<double> cx(10, 0.3), cy(10, 0.4);
    CHECK(same(cx, cy, 0.1) == 90);
  }
}

TEST_CASE("velocity Verlet: total energy KE + SE within 1e-4 over 10000 steps at half the stable step (smooth free vibration)") {
  // The literal criterion. Velocity Verlet's plain energy oscillates by ~(w h)^2/4 of each
  // mode's share (see the test above), so it holds for a vibration whose energy sits in modes that
  // are slow against the step. A smooth field on a free plate still excites fast edge modes, so
  // the initial field is low-pass filtered first: 3000 steps of u <- u + tau a(u) (tau = 0.3
  // stable_dt^2 < 2 / lambda_max) multiply each mode by (1 - tau lambda)^3000, which removes modes
  // with w h above ~0.03 and keeps the slowest. The slowest mode itself leaves ~(w1 h)^2/4 with
  // w1 h = pi c h / L ~ 0.3 dx / L: an 80 x 80 mm square measured 1.02e-4 after the filter
  // (1.46e-4 before), so the plate is a 200 x 20 mm bar in its first axial mode (w1 h ~ 0.0075).
  SingleThread one;
  Plate p;
  p.length = 0.200;
  p.width = 0.020;
  p.dx = 1e-3;
  p.m = 3;
  p.fracture = false;
  p.extra = "[model.bond_based]\nprecision = \"double\"\n";  // the integrator's property, not float round-off
  System sys(p.config());
  const Points& P = sys.points();
  const double L = P.nx * P.dx;
  for (size_t i = 0; i < sys.n(); ++i) sys.u()[2 * i] = 1e-4 * P.dx * std::cos(kPi * P.x[i] / L);
  const double dts = sys.stable_dt();
  std::vector<double> a(2 * sys.n());
  for (int it = 0; it < 3000; ++it) {
    sys.acceleration(0.0, sys.u(), a.data());
    for (size_t k = 0; k < 2 * sys.n(); ++k) sys.u()[k] += 0.3 * dts * dts * a[k];
  }
  const double h = 0.5 * dts;
  const long steps = 10000;
  const double e0 = total_energy(sys);
  double worst = 0;
  sys.set_after_step([&](long step, double, const double*, const double*) {
    if (step % 10 == 0) worst = std::max(worst, std::abs(total_energy(sys) - e0) / e0);
  });
  CHECK(run_verlet(sys, h, steps) == steps);
  MESSAGE(fmt::format("velocity Verlet, 200 x 20 mm bar, filtered first axial mode, h = stable_dt/2, 10000 steps: "
                      "max |E - E0|/E0 = {:.3e}", worst));
  CHECK(worst < 1e-4);
}
