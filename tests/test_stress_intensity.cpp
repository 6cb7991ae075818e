// Stress intensity factors of cracked plates solved quasi-statically ([time] integrator =
// "quasi_static", one load step) and read by the J-integral probe (K = sqrt(J E')), against the
// handbook solutions of linear elastic fracture mechanics:
//   - a centre crack 2a in a plate of full width W under remote tension sigma:
//     K = sigma sqrt(pi a) sqrt(sec(pi a / W)) (Feddersen 1966; within 0.3% of Isida's series for
//     2a / W <= 0.7, as quoted by Tada, Paris & Irwin, The Stress Analysis of Cracks Handbook);
//   - an edge crack a in a long strip of width W under remote tension, its ends free to rotate:
//     K = sigma sqrt(pi a) F(a / W), F(x) = 1.122 - 0.231 x + 10.55 x^2 - 21.71 x^3 + 30.382 x^4
//     (Tada, Paris & Irwin, the same handbook; 0.5% for x <= 0.6).
// Both plates are whole (no symmetry plane used): a [[crack]] table cuts the crack, a traction
// sigma pulls the top edge up and the bottom edge down, and two points on the right edge are held
// (one in x and y, one in x only, a quarter and three quarters up): three constraints, a
// statically determinate support, so with the self-equilibrated tractions their reactions vanish
// at equilibrium and they remove the rigid motion without constraining the plate.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/simulation.hpp"

using namespace pdlab;

namespace {

// A plate of full width W = nW dx (the file's `length`, along x) and height H = hw W (`width`,
// along y, rounded to an even number of rows so that the crack line y = H / 2 runs between two
// rows of points), E = 70 GPa, sigma = 10 MPa, dx = 0.25 mm, horizon m dx. The crack runs along
// y = H / 2: centred (2a = 2 aw W) or from the left edge (a = aw W). One J probe per radius,
// centred on the right-hand tip.
struct Plate {
  bool centre = true;
  long nW = 96, m = 4;
  double hw = 2.0, aw = 0.25, dx = 0.25e-3, E = 70e9, sigma = 10e6;
  // ADR's tolerance: the largest residual force density over the largest applied one (the
  // traction's, on the top and bottom rows). Measured on the bond-based centre crack: 1e-4 stops
  // short of the equilibrium (J 17% low); 3e-5 and 1.5e-5 give K within 0.02% of a double-
  // precision solve to 1e-6; the default mixed precision's floor lies near 1.3e-5 here (at 1e-5
  // ADR had not converged after 200000 iterations), so 3e-5 keeps a margin above it. On the
  // wider bond-based strip of a / W = 0.1 that did not hold: 3e-5 stopped after 5060 iterations
  // with K 1.3% above the converged value (mixed 1.5e-5 after 19532 iterations: K / K_ref =
  // 1.0213; double 1e-5 after 5137: 1.0224), so that case solves in double precision to 1e-5.
  double tolerance = 3e-5;
  std::string rhs = "rhs = \"bond_based\"";
  std::vector<double> radii;  // [m]

  double W() const { return static_cast<double>(nW) * dx; }
  double H() const {
    long rows = std::lround(hw * static_cast<double>(nW));
    return static_cast<double>(rows + rows % 2) * dx;
  }
  double a() const { return aw * W(); }
  double tip_x() const { return centre ? 0.5 * W() + a() : a(); }

  std::string toml() const {
    const double y = 0.5 * H(), rows = H() / dx;
    const double xs = W() - 0.5 * dx, y1 = (std::floor(rows / 4) + 0.5) * dx, y2 = (std::floor(3 * rows / 4) + 0.5) * dx;
    const double x0 = centre ? 0.5 * W() - a() : 0.0, q = dx / 4;
    std::string t = fmt::format(
        "[experiment]\nname = \"stress_intensity\"\n"
        "[geometry]\nlength = {W}\nwidth = {H}\nthickness = 0.001\n"
        "[discretization]\ndx = {dx}\nm = {m}\n"
        "[material]\ngradient = \"homogeneous\"\nE = {E}\nrho = 2700.0\nG0 = 1.0e4\n"
        "[model]\nfracture = false\n{rhs}\n"
        "[[crack]]\nfrom = [{x0}, {y}]\nto = [{tip}, {y}]\n"
        "[[load]]\nkind = \"fixed\"\nbox = [[{xa}, {y1a}], [{xb}, {y1b}]]\n"
        "[[load]]\nkind = \"fixed\"\nbox = [[{xa}, {y2a}], [{xb}, {y2b}]]\ncomponents = [\"x\"]\n"
        "[[load]]\nkind = \"traction\"\nedge = \"top\"\ntraction = [0.0, {s}]\nhistory = [[0.0, 0.0], [1.0, 1.0]]\n"
        "[[load]]\nkind = \"traction\"\nedge = \"bottom\"\ntraction = [0.0, {ms}]\nhistory = [[0.0, 0.0], [1.0, 1.0]]\n"
        "[time]\nintegrator = \"quasi_static\"\nend = 1.0\n"
        "[time.quasi_static]\nload_steps = 1\ntolerance = {tol}\n",
        fmt::arg("W", W()), fmt::arg("H", H()), fmt::arg("dx", dx), fmt::arg("m", m), fmt::arg("E", E),
        fmt::arg("rhs", rhs), fmt::arg("x0", x0), fmt::arg("y", y), fmt::arg("tip", tip_x()), fmt::arg("xa", xs - q),
        fmt::arg("xb", xs + q), fmt::arg("y1a", y1 - q), fmt::arg("y1b", y1 + q), fmt::arg("y2a", y2 - q),
        fmt::arg("y2b", y2 + q), fmt::arg("s", sigma), fmt::arg("ms", -sigma), fmt::arg("tol", tolerance));
    for (size_t k = 0; k < radii.size(); ++k)
      t += fmt::format("[[probe]]\nname = \"r{}\"\nkind = \"j_integral\"\npoint = [{}, {}]\nradius = {}\n", k, tip_x(), y,
                       radii[k]);
    return t + "[output]\nfields = []\nplots = false\n";
  }

  // The handbook K of this plate.
  double reference() const {
    const double x = aw, base = sigma * std::sqrt(std::numbers::pi * a());
    if (centre) return base * std::sqrt(1 / std::cos(std::numbers::pi * a() / W()));
    return base * (1.122 - 0.231 * x + 10.55 * x * x - 21.71 * x * x * x + 30.382 * x * x * x * x);
  }
};

const std::string kStateBased = "rhs = \"state_based\"\n[model.state_based]\nnu = 0.25\nplane = \"stress\"";

struct Measured {
  std::vector<double> J, K;
  long iterations = 0;
};

Measured solve(const Plate& p) {
  register_builtin_plugins();
  const ExperimentConfig cfg = load_experiment_text(p.toml(), "stress_intensity.toml");
  RunOptions opt;
  opt.quiet = true;
  const RunResult r = run_experiment(cfg, opt);
  REQUIRE(r.exit_code == 0);
  Measured out;
  out.iterations = r.summary["integrator_stats"]["iterations"].get<long>();
  for (size_t k = 0; k < p.radii.size(); ++k) {
    const auto& pr = r.summary["probes"][fmt::format("r{}", k)];
    REQUIRE(pr["valid"].get<bool>());
    out.J.push_back(pr["J"].get<double>());
    out.K.push_back(pr["K"].get<double>());
  }
  return out;
}

// K at every radius within 5% of the reference, and J the same at the radii within 5% (path
// independence in a homogeneous plate). Tolerances set before the first run.
void check(const std::string& label, const Plate& p) {
  const Measured v = solve(p);
  const double ref = p.reference();
  std::string line = fmt::format("{}: K_ref = {:.4g} Pa sqrt(m), {} ADR iterations;", label, ref, v.iterations);
  for (size_t k = 0; k < p.radii.size(); ++k)
    line += fmt::format(" R = {} mm: J = {:.4g} J/m^2, K / K_ref = {:.4f};", p.radii[k] * 1e3, v.J[k], v.K[k] / ref);
  MESSAGE(line);
  for (size_t k = 0; k < p.radii.size(); ++k) CHECK(std::abs(v.K[k] / ref - 1) < 0.05);
  for (size_t k = 1; k < p.radii.size(); ++k) CHECK(std::abs(v.J[k] / v.J[0] - 1) < 0.05);
}

}  // namespace

// Centre crack, 2a / W = 0.5, a = 6 horizons (m = 4, horizon 1 mm, W = 24 mm, H = 48 mm: 18432
// points). Probe radii 5 and 3 mm: the disk around the right-hand tip stays a horizon clear of
// the right edge (6 mm away) and holds no other tip (12 mm away); q = 1 out to 2.5 and 1.5
// horizons, past the tip's broken bonds. The height 2W leaves the handbook's infinite strip by
// far less than 1% at this crack length.
TEST_CASE("stress intensity: centre crack 2a/W = 0.5, bond-based, K within 5% of Feddersen's sigma sqrt(pi a sec(pi a/W))") {
  Plate p;
  p.radii = {5e-3, 3e-3};
  check("centre crack, bond-based", p);
}

// The same plate with the linear peridynamic solid in plane stress (E' = E); K of a traction-
// loaded plane body does not depend on Poisson's ratio, so nu = 0.25 checks the same number.
TEST_CASE("stress intensity: centre crack 2a/W = 0.5, state-based plane stress, K within 5% of Feddersen") {
  Plate p;
  p.rhs = kStateBased;
  p.radii = {5e-3, 3e-3};
  check("centre crack, state-based", p);
}

// Edge crack a / W = 0.3, a = 6 horizons (W = 20 mm, H = 40 mm: 12800 points); the disks of 5
// and 3 mm around the tip stay clear of the cracked edge (6 mm away) and of the far edge.
TEST_CASE("stress intensity: edge crack a/W = 0.3, bond-based, K within 5% of Tada, Paris & Irwin's sigma sqrt(pi a) F(a/W)") {
  Plate p;
  p.centre = false, p.nW = 80, p.aw = 0.3;
  p.radii = {5e-3, 3e-3};
  check("edge crack a/W = 0.3, bond-based", p);
}

// The short edge crack needs the widest strip: with a = 4 horizons (the disk must stay inside the
// body, so the radius stays below a) a / W = 0.1 asks for W = 40 mm, H = 80 mm (51200 points,
// about a minute on two cores bond-based, two state-based): the test suite `slow`, skipped by
// default and run by the ctest entry test_stress_intensity_slow (label slow). Probe radii 3.5 and 2.5 mm (q = 1 out to 1.75
// and 1.25 horizons).
TEST_SUITE("slow") {
  TEST_CASE("stress intensity: edge crack a/W = 0.1, bond-based, K within 5% of Tada, Paris & Irwin" * doctest::skip()) {
    Plate p;
    p.centre = false, p.nW = 160, p.aw = 0.1, p.tolerance = 1e-5;
    p.rhs = "rhs = \"bond_based\"\n[model.bond_based]\nprecision = \"double\"";
    p.radii = {3.5e-3, 2.5e-3};
    check("edge crack a/W = 0.1, bond-based", p);
  }
  // The linear peridynamic solid (plane stress, nu = 0.25) on both strips: each iteration costs
  // about twice the bond-based one's.
  TEST_CASE("stress intensity: edge crack a/W = 0.3, state-based plane stress, K within 5% of Tada, Paris & Irwin" * doctest::skip()) {
    Plate p;
    p.centre = false, p.nW = 80, p.aw = 0.3, p.rhs = kStateBased;
    p.radii = {5e-3, 3e-3};
    check("edge crack a/W = 0.3, state-based", p);
  }
  TEST_CASE("stress intensity: edge crack a/W = 0.1, state-based plane stress, K within 5% of Tada, Paris & Irwin" * doctest::skip()) {
    Plate p;
    p.centre = false, p.nW = 160, p.aw = 0.1, p.rhs = kStateBased;
    p.radii = {3.5e-3, 2.5e-3};
    check("edge crack a/W = 0.1, state-based", p);
  }
}
