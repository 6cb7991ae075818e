// Verification of the state-based right-hand side (models/rhs/state_based.cpp: the linear
// peridynamic solid in 2D, Le, Silling & Bobaru 2014) against analytic references:
//   1. Hooke: a homogeneous strain gives W = k' (tr eps)^2 / 2 + mu |dev eps|^2 at an interior
//      point (plane stress k' = E / (2 (1 - nu)), plane strain E / (2 (1 + nu)(1 - 2 nu)))
//   2. fracture energy: breaking every bond across a line costs G0 per unit length
//   3. wave speed: a plane front travels at sqrt(E / (rho (1 - nu^2))) (plane stress) or
//      sqrt(E (1 - nu) / (rho (1 + nu)(1 - 2 nu))) (plane strain); at nu = 1/3 plane stress the
//      state-based and bond-based models give the same arrival
//   4. momentum: the internal forces sum to zero and have no net moment
//   5. breaking: nothing breaks below s0, everything just above it
//   6. velocity Verlet: energy within 1e-4 over 10000 steps at half the stable step; the stable
//      step holds and the run blows up just past the linear limit
//   7. speed changes no answer: 1 and 2 threads, every instruction set, bit for bit
//   8. bad nu or plane: exit 2, one line naming file and key, nothing written
//   9. the contract: ARKODE's stages each get their dilatation (order 4 of a fourth-order
//      table), and a set-up from restored broken flags rebuilds the same model bit for bit
//  10. the force is minus the gradient of the energy (graded plate, plane strain, broken bonds)
// Plates are small so that the file runs in seconds.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <omp.h>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"
#include "plane_pulse.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

constexpr double kPi = std::numbers::pi;

// A rectangular plate with the state-based model, as experiment-file text.
struct Plate {
  double length = 0.02, width = 0.02, dx = 1e-3;
  long m = 4;
  std::string kernel = "conical", bond = "average", rhs = "state_based";
  std::string plane = "stress";
  double nu = 1.0 / 3.0;
  std::string precision = "mixed";
  bool fracture = true;
  std::string gradient = "homogeneous";
  double E = 8e9, rho = 1000, G0 = 100;
  std::string extra;

  std::string toml() const {
    std::string t = fmt::format(
        "[experiment]\nname = \"state_based\"\n[geometry]\nlength = {}\nwidth = {}\n"
        "[discretization]\ndx = {}\nm = {}\npartial_volume = true\n",
        length, width, dx, m);
    if (gradient == "homogeneous")
      t += fmt::format("[material]\ngradient = \"homogeneous\"\nE = {}\nrho = {}\nG0 = {}\n", E, rho, G0);
    else  // the paper's graded material (docs/model.md sec. 11)
      t += "[material]\ngradient = \"" + gradient +
           "\"\naxis = \"y\"\n[material.from]\nE = 10e9\nrho = 1750\nK_IC = 2.2e6\n"
           "[material.to]\nE = 4e9\nrho = 1175\nK_IC = 1.4e6\n";
    t += fmt::format("[model]\nrhs = \"{}\"\nmicromodulus = \"{}\"\nbond = \"{}\"\nfracture = {}\n", rhs, kernel, bond,
                     fracture ? "true" : "false");
    if (rhs == "state_based")
      t += fmt::format("[model.state_based]\nnu = {}\nplane = \"{}\"\nprecision = \"{}\"\n", nu, plane, precision);
    t += "[time]\nend = 1.0\ndt = 1.0e-3\n";
    t += extra;
    return t;
  }
  ExperimentConfig config() const { return load_experiment_text(toml(), "state_based.toml"); }
  double shear() const { return E / (2 * (1 + nu)); }
  double bulk2d() const { return plane == "strain" ? E / (2 * (1 + nu) * (1 - 2 * nu)) : E / (2 * (1 - nu)); }
  double p_wave_speed() const { return std::sqrt((bulk2d() + shear()) / rho); }
};

std::unique_ptr<Integrator> make_verlet() {
  register_builtin_plugins();
  const auto* info = Registry<Integrator>::instance().find("velocity_verlet");
  REQUIRE(info != nullptr);
  return info->make(default_params(info->params));
}

struct SingleThread {
  int saved = omp_get_max_threads();
  SingleThread() { omp_set_num_threads(1); }
  ~SingleThread() { omp_set_num_threads(saved); }
};

double total_energy(const System& s) { return s.kinetic_energy() + s.strain_energy(); }

// |x / ref - 1| <= tol, written out (doctest's Approx adds its scale 1 to the reference, which
// near 1 doubles the tolerance).
bool within(double x, double ref, double tol) { return std::abs(x / ref - 1) <= tol; }

struct Case {
  const char* plane;
  double nu;
};
// The cases: plane stress nu = 0.1, 0.25, 1/3, 0.45; plane strain 0.1, 0.25, 0.4.
const Case kHookeCases[] = {{"stress", 0.1}, {"stress", 0.25}, {"stress", 1.0 / 3.0}, {"stress", 0.45},
                            {"strain", 0.1}, {"strain", 0.25}, {"strain", 0.4}};

}  // namespace

// =====================================================================================
// 1. Hooke's law for a homogeneous strain
// =====================================================================================

// W_PD / W_Hooke at the centre of a plate whose centre point has its whole family inside, for
// the strain (exx, eyy, exy), u = eps (x - x_c).
static double hooke_ratio(const Plate& p, double exx, double eyy, double exy) {
  System sys(p.config());
  const double xc = 0.5 * p.length, yc = 0.5 * p.width;
  for (size_t i = 0; i < sys.n(); ++i) {
    const double X = sys.points().x[i] - xc, Y = sys.points().y[i] - yc;
    sys.u()[2 * i] = exx * X + exy * Y;
    sys.u()[2 * i + 1] = exy * X + eyy * Y;
  }
  std::vector<double> W;
  sys.strain_energy_density(W);
  const int n = sys.points().nx;
  const double tr = exx + eyy, dxx = exx - 0.5 * tr, dyy = eyy - 0.5 * tr;
  const double hooke = 0.5 * p.bulk2d() * tr * tr + p.shear() * (dxx * dxx + dyy * dyy + 2 * exy * exy);
  return W[sys.points().index(n / 2, n / 2)] / hooke;
}

TEST_CASE("state-based Hooke: a homogeneous strain gives k' (tr eps)^2 / 2 + mu |dev eps|^2 within 1% (m = 8)") {
  // The dilatation is exact on a symmetric family (second moments isotropic); the deviatoric
  // sum carries the square grid's fourth-moment anisotropy, about 0.3-0.6% of the shear energy
  // at m = 8 and up to 5% at m = 3, so the 1% check is made at m = 8 (as the bond-based
  // calibration's), with m = 4 reported. Strains: isotropic, uniaxial, pure shear along the
  // axes, simple shear, and a general one.
  register_builtin_plugins();
  const double strains[5][3] = {{1e-4, 1e-4, 0}, {1e-4, 0, 0}, {1e-4, -1e-4, 0}, {0, 0, 1e-4}, {1e-4, -3e-5, 6e-5}};
  for (const char* kernel : {"constant", "conical"})
    for (const Case& c : kHookeCases) {
      INFO("kernel = " << kernel);
      INFO("c.plane = " << c.plane);
      CAPTURE(c.nu);
      Plate p;
      p.kernel = kernel;
      p.plane = c.plane;
      p.nu = c.nu;
      std::string line = fmt::format("W_PD / W_Hooke, {} kernel, plane {}, nu = {:.4f}:", kernel, c.plane, c.nu);
      for (long m : {4L, 8L}) {
        p.m = m;
        p.length = p.width = (2 * m + 5) * p.dx;
        line += fmt::format("  m={}:", m);
        for (const auto& e : strains) {
          const double r = hooke_ratio(p, e[0], e[1], e[2]);
          line += fmt::format(" {:.4f}", r);
          if (m == 8) CHECK(within(r, 1.0, 0.01));
        }
      }
      MESSAGE(line);
    }
}

// =====================================================================================
// 2. Fracture energy: s0 from G0 (state_based.cpp: G0 = s0^2 delta (4 mu A1 + (2 k' - 4 mu) A2))
// =====================================================================================

// Energy per unit length to break every bond crossing the vertical line between the two middle
// grid columns: each crossing bond at its own s0 (e = s0 |xi|), every other bond at rest, and
// the energy the LPS stores at each point then (state_based.cpp's W_i, computed here from the
// model's bond arrays), summed over both sides for the points of one interior row and divided by
// that row's share of the line, dx * h. The plate is wide enough that every point within a
// horizon of the line has its whole family.
static double lps_fracture_ratio(const Plate& base) {
  Plate p = base;
  const long m = p.m;
  const int nx = static_cast<int>(4 * m + 4), ny = static_cast<int>(2 * m + 3);
  p.length = nx * p.dx;
  p.width = ny * p.dx;
  System sys(p.config());
  const BondFamily& B = sys.bonds();
  const Points& P = sys.points();
  const std::vector<double>& om = test::bond_array(sys, "influence_volume");
  const std::vector<double>& mu = test::bond_array(sys, "shear_modulus");
  const std::vector<double>& s0 = test::bond_array(sys, "critical_stretch");
  const double line = (nx / 2) * p.dx;
  const int row = ny / 2;
  double work = 0;
  for (int ci = 0; ci < nx; ++ci) {
    const size_t i = P.index(ci, row);
    const bool left = P.x[i] < line;
    double mi = 0, S = 0;
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      mi += om[k] * B.len[k] * B.len[k];
      if ((P.x[B.nbr[k]] < line) != left) S += om[k] * B.len[k] * s0[k] * B.len[k];
    }
    const double th = 2 * S / mi;
    double dev = 0;
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      const double e = (P.x[B.nbr[k]] < line) != left ? s0[k] * B.len[k] : 0.0;
      const double ed = e - 0.5 * th * B.len[k];
      dev += mu[k] * om[k] * ed * ed;
    }
    work += P.vol[i] * (0.5 * p.bulk2d() * th * th + 4 / mi * dev);
  }
  return work / (p.dx * P.thickness) / p.G0;
}

TEST_CASE("state-based fracture energy: breaking every bond across a line costs G0 per unit length within 5%") {
  register_builtin_plugins();
  for (const char* kernel : {"constant", "conical"})
    for (const Case& c : {Case{"stress", 0.25}, Case{"stress", 1.0 / 3.0}, Case{"stress", 0.45}, Case{"strain", 0.25},
                          Case{"strain", 0.4}}) {
      INFO("kernel = " << kernel);
      INFO("c.plane = " << c.plane);
      CAPTURE(c.nu);
      Plate p;
      p.kernel = kernel;
      p.plane = c.plane;
      p.nu = c.nu;
      std::string line = fmt::format("G_PD / G0, {} kernel, plane {}, nu = {:.4f}:", kernel, c.plane, c.nu);
      for (long m : {3L, 4L, 8L}) {
        p.m = m;
        const double r = lps_fracture_ratio(p);
        line += fmt::format("  m={}: {:.4f}", m, r);
        if (m >= 4) CHECK(within(r, 1.0, 0.05));
      }
      MESSAGE(line);
    }
}

TEST_CASE("state-based fracture energy: at nu = 1/3 plane stress s0 is the bond-based model's") {
  // k' = 2 mu there: the LPS is the pairwise model with the same pair stiffness (state_based.cpp),
  // so its fracture-energy integral and the bond-based one must give one s0 (micromodulus.hpp:
  // constant kernel s0 = sqrt(4 pi G0 / (9 E d)), conical sqrt(5 pi G0 / (9 E d))).
  register_builtin_plugins();
  for (const char* kernel : {"constant", "conical"}) {
    INFO("kernel = " << kernel);
    Plate p;
    p.kernel = kernel;
    p.length = p.width = 0.008;
    System sb(p.config());
    p.rhs = "bond_based";
    System bb(p.config());
    const double s_sb = test::bond_array(sb, "critical_stretch")[0], s_bb = test::bond_array(bb, "critical_stretch")[0];
    CHECK(within(s_sb, s_bb, 1e-4));  // the quadrature of A1 (state_based.cpp)
  }
}

// =====================================================================================
// 3. Wave speed
// =====================================================================================

// The bond-based suite's plane-front experiment (test_verification.cpp): a step traction over the
// bottom edge of a wide plate, arrival at half the plateau at two depths, speed from their
// difference; returns the speed and, in *late, the arrival at the deeper row.
static double plane_wave_speed(const Plate& base, double c_ref, double* late, long m = 4) {
  Plate p = base;
  p.length = 0.240;
  p.width = 0.080;
  p.dx = 1e-3;
  p.m = m;
  p.fracture = false;
  const double sigma = 1e6;
  p.extra = fmt::format("[[load]]\nkind = \"traction\"\nedge = \"bottom\"\ntraction = [0.0, {}]\n", sigma);
  System sys(p.config());
  const double plateau = sigma / (p.rho * c_ref);
  const Points& P = sys.points();
  const double depth_want[2] = {0.010, 0.045};
  std::vector<uint32_t> probe[2];
  for (int r = 0; r < 2; ++r) {
    const int row = static_cast<int>(depth_want[r] / p.dx);
    for (int ci = P.nx / 2 - 10; ci < P.nx / 2 + 10; ++ci) probe[r].push_back(static_cast<uint32_t>(P.index(ci, row)));
  }
  const double depth[2] = {P.y[probe[0][0]], P.y[probe[1][0]]};
  const double t_other = std::min(2 * p.width - depth[1], 0.5 * p.length - 10 * p.dx) / c_ref;
  const double t_end = 1.3 * depth[1] / c_ref;
  REQUIRE(t_end < 0.9 * t_other);
  const auto arrival = test::half_plateau_arrivals(sys, probe, plateau, t_end);
  REQUIRE(arrival[0] > 0);
  REQUIRE(arrival[1] > 0);
  *late = arrival[1];
  return (depth[1] - depth[0]) / (arrival[1] - arrival[0]);
}

TEST_CASE("state-based wave speed: a plane front travels at the P-wave speed of plane stress or plane strain within 3%") {
  for (const Case& c : {Case{"stress", 0.25}, Case{"strain", 0.4}}) {
    INFO("c.plane = " << c.plane);
    CAPTURE(c.nu);
    Plate p;
    p.plane = c.plane;
    p.nu = c.nu;
    const double c_ref = p.p_wave_speed();
    double late = 0;
    const double speed = plane_wave_speed(p, c_ref, &late);
    MESSAGE(fmt::format("plane {}, nu = {}: speed {:.1f} m/s vs {:.1f} m/s, error {:+.2f}%", c.plane, c.nu, speed, c_ref,
                        100 * (speed / c_ref - 1)));
    CHECK(within(speed, c_ref, 0.03));
  }
}

TEST_CASE("state-based wave speed: at nu = 1/3 plane stress the travel time is the bond-based model's within 1%") {
  // There k' = 2 mu and the state-based model is the pairwise model with the bond-based pair
  // stiffness (state_based.cpp). The bulk travel time between the rows at 10 and 45 mm depth is
  // compared (the bond-based suite's measure, free of the start-up at the loaded edge). The
  // absolute arrival is reported too: it differs by the loaded edge's layer, one horizon deep,
  // where the bond-based points lack bonds and are soft, while the state-based weighted volume
  // counts only the bonds a point has (the surface effect; Le & Bobaru 2018).
  Plate p;
  const double c_ref = p.p_wave_speed();  // sqrt(9E/(8 rho)) for both
  double late_sb = 0, late_bb = 0;
  const double v_sb = plane_wave_speed(p, c_ref, &late_sb);
  p.rhs = "bond_based";
  const double v_bb = plane_wave_speed(p, c_ref, &late_bb);
  const double span = 0.035;  // the rows' distance (45 - 10 mm, to the grid: both rows are row centres)
  MESSAGE(fmt::format("travel time 10 -> 45 mm: state-based {:.4f} us, bond-based {:.4f} us ({:+.2f}%); arrival at 45 mm: "
                      "{:.4f} us vs {:.4f} us ({:+.2f}%)",
                      span / v_sb * 1e6, span / v_bb * 1e6, 100 * (v_bb / v_sb - 1), late_sb * 1e6, late_bb * 1e6,
                      100 * (late_sb / late_bb - 1)));
  CHECK(within(v_bb / v_sb, 1.0, 0.01));  // travel time ratio = inverse speed ratio
}

// =====================================================================================
// 4. Momentum
// =====================================================================================

TEST_CASE("state-based momentum: sum V rho a = 0 and no net moment (graded plate, cracks, broken bonds, random u)") {
  // Linear momentum is exact (each pair's force is one value, negated for the twin). The moment
  // vanishes with forces along the deformed bonds: to double round-off in double, to the float
  // unit round-off (6e-8 of sum |x||F|) in mixed precision.
  std::string precision;
  double torque_tol = 0;
  SUBCASE("double") { precision = "double", torque_tol = 1e-13; }
  SUBCASE("mixed") { precision = "mixed", torque_tol = 6e-8; }
  for (const Case& c : {Case{"stress", 0.2}, Case{"strain", 0.4}}) {
    CAPTURE(precision);
    INFO("c.plane = " << c.plane);
    Plate p;
    p.length = 0.030;
    p.width = 0.020;
    p.m = 3;
    p.gradient = "linear";
    p.bond = "composite_weighted";
    p.plane = c.plane;
    p.nu = c.nu;
    p.precision = precision;
    p.extra = "[[crack]]\nfrom = [0.015, 0.0]\nto = [0.015, 0.008]\n[[crack]]\nfrom = [0.004, 0.013]\nto = [0.022, 0.017]\n";
    System sys(p.config());
    REQUIRE(sys.disc().precrack_bonds() > 0);
    const BondFamily& B = sys.bonds();
    std::vector<uint8_t> broken = B.broken;
    std::mt19937_64 rng(12345);
    for (size_t k = 0; k < B.size(); ++k)
      if (!broken[k] && rng() % 7 == 0)
        for (uint32_t kk : {static_cast<uint32_t>(k), B.twin[k]}) broken[kk] = 1;
    sys.set_broken(std::move(broken));
    std::uniform_real_distribution<double> U(-1, 1);
    for (double& u : sys.state().y()) u = 2e-5 * U(rng);
    std::vector<double> a(2 * sys.n());
    sys.acceleration(0.0, sys.u(), a.data());
    const Points& P = sys.points();
    double fx = 0, fy = 0, scale = 0, torque = 0, tscale = 0;
    for (size_t i = 0; i < sys.n(); ++i) {
      const double m = P.vol[i] * P.rho[i];
      const double ax = m * a[2 * i], ay = m * a[2 * i + 1];
      fx += ax, fy += ay, scale += std::hypot(ax, ay);
      const double X = P.x[i] + sys.u()[2 * i], Y = P.y[i] + sys.u()[2 * i + 1];
      torque += X * ay - Y * ax;
      tscale += std::hypot(X, Y) * std::hypot(ax, ay);
    }
    MESSAGE(fmt::format("momentum ({}, plane {}): |sum F| / sum |F| = {:.2e}, moment {:.2e}", precision, c.plane,
                        std::hypot(fx, fy) / scale, std::abs(torque) / tscale));
    REQUIRE(scale > 0);
    CHECK(std::hypot(fx, fy) <= 1e-13 * scale);
    CHECK(std::abs(torque) <= torque_tol * tscale);
  }
}

// =====================================================================================
// 5. Breaking
// =====================================================================================

TEST_CASE("state-based breaking: a uniform expansion just below s0 breaks nothing, just above it every bond") {
  Plate p;
  p.length = p.width = 0.011;
  p.m = 3;
  p.nu = 0.25;
  System sys(p.config());
  const std::vector<double>& s0s = test::bond_array(sys, "critical_stretch");
  const double s0 = s0s[0];
  for (double s : s0s) REQUIRE(within(s, s0, 1e-14));
  for (double f : {1 - 1e-6, 1 + 1e-6}) {
    for (size_t i = 0; i < sys.n(); ++i) {
      sys.u()[2 * i] = f * s0 * sys.points().x[i];
      sys.u()[2 * i + 1] = f * s0 * sys.points().y[i];
    }
    CHECK(sys.break_bonds(0.0, sys.u()) == (f < 1 ? 0u : sys.bonds().size()));
  }
  std::vector<double> a(2 * sys.n());
  sys.acceleration(0.0, sys.u(), a.data());  // every bond broken: no force anywhere
  for (double x : a) CHECK(x == 0.0);
}

// =====================================================================================
// 6. Velocity Verlet: energy and the stable step
// =====================================================================================

TEST_CASE("state-based velocity Verlet: KE + SE within 1e-4 over 10000 steps at half the stable step") {
  // The bond-based suite's case (test_verification.cpp, the filtered first axial mode of a
  // 200 x 20 mm bar) with the state-based model at nu = 0.25 plane stress, where the dilatation
  // terms act, in the default mixed precision (the loops a run uses; the double loops take four
  // times as long): the check is the integrator's and the model's energy consistency (the force
  // is the exact derivative of the energy), with float round-off in the force on top.
  SingleThread one;
  Plate p;
  p.length = 0.200;
  p.width = 0.020;
  p.m = 3;
  p.nu = 0.25;
  p.fracture = false;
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
  auto vv = make_verlet();
  vv->init(sys, 0.0, h);
  vv->advance_to(static_cast<double>(steps) * h);
  sys.set_after_step(nullptr);
  CHECK(vv->steps() == steps);
  MESSAGE(fmt::format("state-based velocity Verlet, 200 x 20 mm bar, 10000 steps: max |E - E0|/E0 = {:.3e}", worst));
  CHECK(worst < 1e-4);
}

namespace {
// Energy of a run with step dt from small random displacements: max |E - E0| / E0, and whether
// it blew up (energy above 1e8 E0 or not finite).
bool blows_up(System& sys, double dt, long steps) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> U(-1, 1);
  std::fill(sys.state().y().begin(), sys.state().y().end(), 0.0);
  for (size_t k = 0; k < 2 * sys.n(); ++k) sys.u()[k] = 1e-9 * U(rng);
  const double e0 = total_energy(sys);
  bool over = false;
  sys.set_after_step([&](long, double, const double*, const double*) {
    if (over) return;
    const double e = total_energy(sys);
    if (!std::isfinite(e) || e > 1e8 * e0) over = true;
  });
  auto vv = make_verlet();
  vv->init(sys, 0.0, dt);
  for (long done = 0; done < steps && !over; done += 100)
    vv->advance_to(static_cast<double>(std::min(steps, done + 100)) * dt);
  sys.set_after_step(nullptr);
  return over;
}
}  // namespace

TEST_CASE("state-based velocity Verlet: the stable-step estimate holds, and the run blows up just past omega_max dt = 2") {
  // As the bond-based test: the estimate (a Gershgorin bound of the linearised operator,
  // state_based.cpp stiffness_sum) is stable and within 3x of the real limit, and the limit found
  // by bisection is 2 / omega_max (power iteration) within 2%.
  SingleThread one;
  for (const Case& c : {Case{"stress", 0.25}, Case{"strain", 0.4}}) {
    INFO("c.plane = " << c.plane);
    CAPTURE(c.nu);
    Plate p;
    p.m = 3;
    p.nu = c.nu;
    p.plane = c.plane;
    p.fracture = false;
    p.precision = "double";
    System sys(p.config());
    const double dt0 = sys.stable_dt();
    const long steps = 2000;
    CHECK_FALSE(blows_up(sys, dt0, steps));
    double lo = 1.0, hi = 4.0;
    REQUIRE(blows_up(sys, hi * dt0, steps));
    while (hi - lo > 2e-3) {
      const double mid = 0.5 * (lo + hi);
      (blows_up(sys, mid * dt0, steps) ? hi : lo) = mid;
    }
    std::vector<double> x(2 * sys.n()), a(2 * sys.n());
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(-1, 1);
    for (double& e : x) e = U(rng);
    double lambda = 0;
    for (int it = 0; it < 400; ++it) {
      double nx = 0;
      for (double e : x) nx += e * e;
      const double scale = 1e-9 * std::sqrt(static_cast<double>(x.size()) / nx);
      for (size_t k = 0; k < x.size(); ++k) sys.u()[k] = scale * x[k];
      sys.acceleration(0.0, sys.u(), a.data());
      double ua = 0, uu = 0;
      for (size_t k = 0; k < x.size(); ++k) ua -= sys.u()[k] * a[k], uu += sys.u()[k] * sys.u()[k];
      lambda = ua / uu;
      for (size_t k = 0; k < x.size(); ++k) x[k] = -a[k];
    }
    const double predicted = 2.0 / std::sqrt(lambda) / dt0;
    MESSAGE(fmt::format("plane {}, nu = {}: estimate {:.4g} s; blows up from {:.3f} x; linear theory {:.3f} x", c.plane,
                        c.nu, dt0, hi, predicted));
    CHECK(hi > 1.0);
    CHECK(hi < 3.0);
    CHECK(within(hi, predicted, 0.02));
    CHECK(blows_up(sys, 1.05 * hi * dt0, steps));
    CHECK_FALSE(blows_up(sys, 0.95 * lo * dt0, steps));
  }
}

// =====================================================================================
// 7. Speed changes no answer
// =====================================================================================

// A graded 20 mm wide plate of the given length, dx = 0.5 mm, m = 3, nu = 0.3, composite weighted
// bonds, G0 = 5 J/m^2: the fracture runs below build on it.
static Plate graded_fracture_plate(double length) {
  Plate p;
  p.length = length;
  p.width = 0.020;
  p.dx = 0.5e-3;
  p.m = 3;
  p.nu = 0.3;
  p.gradient = "linear";
  p.bond = "composite_weighted";
  p.G0 = 5;
  return p;
}

namespace {
// A small fracture run (pre-crack, impact, no-fail box) with `threads` threads; the final state
// and the broken flags.
struct RunResult {
  std::vector<double> state;
  std::vector<uint8_t> broken;
  size_t broken_count = 0;
};
RunResult small_fracture_run(int threads, const std::string& simd, const std::string& precision) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  Plate p = graded_fracture_plate(0.040);
  p.precision = precision;
  p.extra = fmt::format(
      "[[crack]]\nfrom = [0.020, 0.0]\nto = [0.020, 0.006]\n"
      "[[no_fail]]\nbox = [[0.015, 0.017], [0.025, 0.020]]\n"
      "[[load]]\nkind = \"traction\"\nedge = \"top\"\nspan = [0.017, 0.023]\ntraction = [0.0, -200.0e6]\n");
  std::string toml = p.toml();
  toml.insert(toml.find("[time]"), "simd = \"" + simd + "\"\n");  // into [model.state_based]
  ExperimentConfig cfg = load_experiment_text(toml, "state_based.toml");
  System sys(cfg);
  auto vv = make_verlet();
  const double h = 0.5 * sys.stable_dt();
  vv->init(sys, 0.0, h);
  vv->advance_to(400 * h);
  omp_set_num_threads(saved);
  return {sys.state().y(), sys.bonds().broken, sys.counters().broken_directed};
}
}  // namespace

TEST_CASE("state-based speed changes no answer: 1 and 2 threads, every instruction set, bit for bit") {
  const RunResult ref = small_fracture_run(1, "scalar", "mixed");
  MESSAGE(fmt::format("small fracture run: {} directed bonds broken", ref.broken_count));
  REQUIRE(ref.broken_count > 0);  // the run exercises the break path
  for (const char* simd : {"scalar", "avx2", "avx512"})
    for (int threads : {1, 2}) {
      INFO("simd = " << simd);
      CAPTURE(threads);
      RunResult r;
      try {
        r = small_fracture_run(threads, simd, "mixed");
      } catch (const InputError&) {
        MESSAGE(fmt::format("{} not available on this CPU: skipped", simd));
        continue;
      }
      CHECK(r.broken == ref.broken);
      CHECK(r.state == ref.state);  // bitwise: std::vector<double>::operator== compares every value
    }
  // Mixed against double: float per bond moves no answer of the run's kind (the same bonds
  // break; displacements agree to a small fraction of their range).
  const RunResult dbl = small_fracture_run(2, "auto", "double");
  double umax = 0, diff = 0;
  for (size_t k = 0; k < ref.state.size() / 2; ++k) {
    umax = std::max(umax, std::abs(dbl.state[k]));
    diff = std::max(diff, std::abs(dbl.state[k] - ref.state[k]));
  }
  MESSAGE(fmt::format("mixed vs double: {} vs {} bonds broken; max |du| / max |u| = {:.2e}", ref.broken_count,
                      dbl.broken_count, diff / umax));
  CHECK(diff <= 1e-3 * umax);
}

// =====================================================================================
// 8. Bad input
// =====================================================================================

TEST_CASE("state-based bad input: nu out of range for the plane, or an unknown plane: exit 2, one line, nothing written") {
  test::TempDir dir("state_based", "bad");
  Plate p;
  p.length = p.width = 0.01;
  struct Bad {
    const char* plane;
    double nu;
    const char* key;
  };
  for (const Bad& b : {Bad{"stress", 1.0, "model.state_based.nu"}, Bad{"stress", -1.0, "model.state_based.nu"},
                       Bad{"strain", 0.5, "model.state_based.nu"}, Bad{"strain", 0.7, "model.state_based.nu"},
                       Bad{"membrane", 0.3, "model.state_based.plane"}}) {
    INFO("b.plane = " << b.plane);
    CAPTURE(b.nu);
    p.plane = b.plane;
    p.nu = b.nu;
    const auto file = dir / "bad.toml";
    test::write_text(file, p.toml());
    const auto out = dir / "out";
    const auto log = dir / "log.txt";
    const int rc = test::shell(fmt::format("{} run {} --out {} > {} 2>&1", PDLAB_EXE, test::quote(file), test::quote(out),
                                           test::quote(log)));
    const std::string text = test::read_text(log);
    CAPTURE(text);
    CHECK(rc == 2);
    CHECK(test::lines(text).size() == 1);
    CHECK(test::contains(text, "bad.toml"));
    CHECK(test::contains(text, b.key));
    CHECK_FALSE(std::filesystem::exists(out));
  }
}

// =====================================================================================
// 9. The contract: ARKODE's stages and a set-up after a restore
// =====================================================================================

namespace {
// The ARKODE suite's smooth wave (tests/test_arkode.cpp): a radial pulse on a 24 x 24 mm plate,
// no fracture, state-based in double at nu = 0.25; displacements at T after `steps` fixed steps.
std::vector<double> sb_wave_run(const std::string& method, double T, long steps) {
  Plate p;
  p.length = p.width = 0.024;
  p.m = 3;
  p.nu = 0.25;
  p.precision = "double";
  p.fracture = false;
  p.E = 70e9, p.rho = 2700;
  std::string toml = p.toml();
  toml.replace(toml.find("[time]"), std::string::npos,
               "[time]\nend = 5.0e-6\ndt = 0.05e-6\nintegrator = \"arkode\"\n[time.arkode]\nmethod = \"" + method + "\"\n");
  ExperimentConfig cfg = load_experiment_text(toml, "state_based.toml");
  System S(cfg);
  const double xc = 0.011, yc = 0.013, w = 3.0e-3, A = 1.0e-6;
  for (size_t i = 0; i < S.n(); ++i) {
    const double dx = S.points().x[i] - xc, dy = S.points().y[i] - yc;
    const double g = A * std::exp(-(dx * dx + dy * dy) / (2 * w * w)) / w;
    S.u()[2 * i] = g * dx;
    S.u()[2 * i + 1] = g * dy;
  }
  const auto* info = Registry<Integrator>::instance().find("arkode");
  REQUIRE(info != nullptr);
  auto integ = info->make(cfg.time.params);
  integ->init(S, 0.0, T / static_cast<double>(steps));
  integ->advance_to(T);
  return std::vector<double>(S.u(), S.u() + 2 * S.n());
}
double l2_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t k = 0; k < a.size(); ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s);
}
}  // namespace

TEST_CASE("state-based ARKODE: a fourth-order table converges at order 4, so every stage has its own dilatation") {
  // The System calls precompute(u) before every stage's acceleration (plugins.hpp); a stage that
  // used the dilatation of the step's start would make the method first order. Reference: the
  // 13-stage eighth-order table at 160 steps (test_arkode.cpp's design).
  register_builtin_plugins();
  const double T = 2.0e-6;
  const auto ref = sb_wave_run("ARKODE_FEHLBERG_13_7_8", T, 160);
  const double e1 = l2_diff(sb_wave_run("ARKODE_ZONNEVELD_5_3_4", T, 20), ref);
  const double e2 = l2_diff(sb_wave_run("ARKODE_ZONNEVELD_5_3_4", T, 40), ref);
  const double order = std::log2(e1 / e2);
  MESSAGE(fmt::format("state-based, ARKODE_ZONNEVELD_5_3_4: errors {:.3e} (20 steps), {:.3e} (40 steps), order {:.2f}", e1,
                      e2, order));
  CHECK(std::abs(order - 4.0) < 0.3);
}

TEST_CASE("state-based restore: a fresh set-up from the broken flags gives the same forces bit for bit") {
  // A checkpoint's restore writes `broken` into a freshly built System through System::set_broken():
  // the model must rebuild exactly what the running one holds (its weighted volume counts every
  // bond of the family, its N the intact ones), or a resumed run would differ.
  Plate p = graded_fracture_plate(0.030);
  p.extra = "[[crack]]\nfrom = [0.015, 0.0]\nto = [0.015, 0.005]\n"
            "[[load]]\nkind = \"traction\"\nedge = \"top\"\nspan = [0.012, 0.018]\ntraction = [0.0, -200.0e6]\n";
  const ExperimentConfig cfg = p.config();
  System run(cfg);
  auto vv = make_verlet();
  const double h = 0.5 * run.stable_dt();
  vv->init(run, 0.0, h);
  vv->advance_to(300 * h);
  REQUIRE(run.counters().broken_directed > 0);
  System fresh(cfg);
  fresh.state().y() = run.state().y();
  fresh.set_broken(run.bonds().broken);
  std::vector<double> a1(2 * run.n()), a2(2 * run.n());
  run.acceleration(300 * h, run.u(), a1.data());
  fresh.acceleration(300 * h, fresh.u(), a2.data());
  MESSAGE(fmt::format("{} directed bonds broken before the restore", run.counters().broken_directed));
  CHECK(a1 == a2);
  std::vector<double> W1, W2;
  run.strain_energy_density(W1);
  fresh.strain_energy_density(W2);
  CHECK(W1 == W2);
}

TEST_CASE("state-based force is minus the gradient of the energy (graded, plane strain, pre-crack, broken bonds)") {
  // rho_i V_i a_i = -d(sum_j V_j W_j)/du_i exactly (state_based.cpp: the force is the energy's
  // derivative, D_i included, which is where a graded family or broken bonds make it non-zero):
  // central differences of the model's double energy, step 1e-9 m on displacements ~1e-6 m.
  Plate p;
  p.length = 0.020;
  p.width = 0.015;
  p.m = 3;
  p.gradient = "linear";
  p.bond = "composite_weighted";
  p.plane = "strain";
  p.nu = 0.3;
  p.precision = "double";
  p.extra = "[[crack]]\nfrom = [0.010, 0.0]\nto = [0.010, 0.006]\n";
  System sys(p.config());
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  const BondFamily& B = sys.bonds();
  std::vector<uint8_t> broken = B.broken;
  for (size_t k = 0; k < B.size(); ++k)
    if (!broken[k] && rng() % 9 == 0) broken[k] = broken[B.twin[k]] = 1;
  sys.set_broken(std::move(broken));
  for (size_t k = 0; k < 2 * sys.n(); ++k) sys.u()[k] = 1e-6 * U(rng);
  std::vector<double> a(2 * sys.n());
  sys.acceleration(0.0, sys.u(), a.data());
  const double worst = test::energy_gradient_error(sys, a, {5, 40, 77, 150, 151, 200, 250});
  MESSAGE(fmt::format("max |F + dU/du| / |F| over 14 components: {:.2e}", worst));
  CHECK(worst < 1e-7);  // central differences: h^2 terms and round-off of U ~ 1e-10 here
}
