// Quasi-static solves ([time] integrator = "quasi_static", adaptive dynamic relaxation): static
// equilibria against the linear elastic solutions they must reproduce, the observers of such a
// run, and the input a quasi-static run refuses.
//   - a bar under uniaxial stress: u_x(x2) - u_x(x1) = sigma (x2 - x1) / E (Hooke's law in plane
//     stress; E the models' plane-stress modulus), bond-based and state-based;
//   - a three-point-bend beam (label `slow`, test_quasi_static_slow): the mid-span deflection of
//     Timoshenko beam theory, P L^3 / (48 E I) + P L / (4 kappa G A).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/simulation.hpp"
#include "test_util.hpp"

using namespace pdlab;
using namespace pdlab::test;

namespace {

// A bar [0, L] x [0, W] pulled by a traction sigma on its right end, ramped over the load steps;
// the left end held in x (rollers) and its middle point in y. `extra` goes into [model].
struct Bar {
  double L = 0.16, W = 0.12, dx = 1e-3, E = 70e9, sigma = 10e6;
  long m = 6, load_steps = 2;
  double tolerance = 1e-5;
  std::string rhs = "bond_based", kernel = "constant", rhs_table, extra;

  std::string toml() const {
    const double yc = (std::floor(W / dx / 2) + 0.5) * dx;  // a cell centre at mid-height
    std::string t = fmt::format(
        "[experiment]\nname = \"qs_bar\"\n"
        "[geometry]\nlength = {L}\nwidth = {W}\nthickness = 0.001\n"
        "[discretization]\ndx = {dx}\nm = {m}\n"
        "[material]\ngradient = \"homogeneous\"\nE = {E}\nrho = 2700.0\nG0 = 1.0e4\n"
        "[model]\nrhs = \"{rhs}\"\nmicromodulus = \"{kernel}\"\nfracture = false\n{rhs_table}"
        "[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [{h}, {W}]]\ncomponents = [\"x\"]\n"
        "[[load]]\nkind = \"fixed\"\nbox = [[0.0, {yc}], [{h}, {yc}]]\ncomponents = [\"y\"]\n"
        "[[load]]\nkind = \"traction\"\nedge = \"right\"\ntraction = [{sigma}, 0.0]\nhistory = [[0.0, 0.0], [1.0, 1.0]]\n"
        "[time]\nintegrator = \"quasi_static\"\nend = 1.0\n"
        "[time.quasi_static]\nload_steps = {steps}\ntolerance = {tol}\n"
        "[output]\nfields = [\"displacement\"]\nsnapshots = [1.0]\nplots = false\n{extra}",
        fmt::arg("L", L), fmt::arg("W", W), fmt::arg("dx", dx), fmt::arg("m", m), fmt::arg("E", E),
        fmt::arg("rhs", rhs), fmt::arg("kernel", kernel), fmt::arg("rhs_table", rhs_table), fmt::arg("h", dx / 2), fmt::arg("yc", yc),
        fmt::arg("sigma", sigma), fmt::arg("steps", load_steps), fmt::arg("tol", tolerance), fmt::arg("extra", extra));
    return t;
  }
};

RunResult run_text(const std::string& text) {
  register_builtin_plugins();
  const ExperimentConfig cfg = load_experiment_text(text, "qs.toml");
  RunOptions opt;
  opt.quiet = true;
  opt.keep_results = true;
  return run_experiment(cfg, opt);
}

// The mean u_x over the column of points nearest x [m], from the last snapshot.
double column_mean_ux(const RunResult& r, double x, double dx) {
  const auto& u = r.snapshots.back().fields.at("displacement");  // 3 per point
  double sum = 0;
  long count = 0;
  for (size_t i = 0; 2 * i < r.coordinates.size(); ++i)
    if (std::abs(r.coordinates[2 * i] - x) < dx / 2) sum += u[3 * i], ++count;
  REQUIRE(count > 0);
  return sum / static_cast<double>(count);
}

// The bar's strain between the columns at L/4 and 3L/4 over sigma / E. Why that measure and
// that size: the pulled and the held end are PD surfaces (their points miss part of their
// family, so the layer one horizon deep is softer, and the traction acts on one layer of
// points), and the strain there is not sigma / E; the columns lie L/4 = 6.7 horizons inside
// them, where the end layers no longer matter. The free long edges are surfaces too: plane
// sections stay plane, so the strain is sigma W / (the integral of the local modulus across the
// width), larger than sigma / E by the soft layers' share, about 0.2 delta / W. And the grid's
// quadrature of the horizon integral sets the bulk modulus itself (test_verification's
// calibration case: the constant kernel's is 2% stiff at m = 3, 0.6% at m = 6). Measured with
// this bond-based bar (mixed precision, tolerance 1e-5): m = 3, W = 20 delta: 0.968; m = 6,
// W = 10 delta: 1.014; m = 6, W = 20 delta (the default here): 1.001.
double strain_ratio(const Bar& b, const RunResult& r) {
  REQUIRE(r.exit_code == 0);
  const double x1 = (std::floor(b.L / 4 / b.dx) + 0.5) * b.dx, x2 = (std::floor(3 * b.L / 4 / b.dx) + 0.5) * b.dx;
  const double strain = (column_mean_ux(r, x2, b.dx) - column_mean_ux(r, x1, b.dx)) / (x2 - x1);
  return strain / (b.sigma / b.E);
}

}  // namespace

TEST_CASE("quasi-static bar, bond-based: strain within 2% of sigma / E (uniaxial stress, plane-stress E)") {
  Bar b;
  const RunResult r = run_text(b.toml());
  const double ratio = strain_ratio(b, r);
  MESSAGE(fmt::format("bond-based bar: strain / (sigma/E) = {:.5f}, {} ADR iterations", ratio,
                      r.summary["integrator_stats"]["iterations"].get<long>()));
  CHECK(std::abs(ratio - 1) < 0.02);
  // One history row per load step (and the one at t = 0), each with its iterations and residual.
  const auto& cols = r.history_columns;
  const auto col = [&](const std::string& name) {
    const auto it = std::find(cols.begin(), cols.end(), name);
    REQUIRE(it != cols.end());
    return static_cast<size_t>(it - cols.begin());
  };
  REQUIRE(r.history.size() == static_cast<size_t>(b.load_steps) + 1);
  for (size_t k = 1; k < r.history.size(); ++k) {
    CHECK(r.history[k][col("iterations")] > 0);
    CHECK(r.history[k][col("residual")] <= b.tolerance);
    CHECK(r.history[k][col("kinetic_energy")] == 0.0);  // an equilibrium
  }
  // The load is proportional to t: at half the load, half the strain energy's square root.
  const double U1 = r.history[1][col("strain_energy")], U2 = r.history[2][col("strain_energy")];
  CHECK(std::sqrt(U1 / U2) == doctest::Approx(0.5).epsilon(1e-3));
  // Linear elastic, loaded along a straight path: the work of the traction (trapezoid rule over
  // the load steps, exact for a force linear in u) is the strain energy stored.
  CHECK(r.summary["energy"]["external_work"].get<double>() == doctest::Approx(U2).epsilon(1e-3));
  CHECK(r.summary["integrator_stats"]["iterations_per_step"].size() == static_cast<size_t>(b.load_steps));
}

TEST_CASE("quasi-static bar, state-based: strain within 2% of sigma / E (plane stress, nu = 0.25)") {
  Bar b;
  // The state-based model's own discretization error at this size (bars 20 horizons wide,
  // nu = 0.25, measured): m = 6 constant influence 0.981, m = 8 constant 0.978, m = 6 conical
  // 0.985; the conical one here.
  b.rhs = "state_based";
  b.kernel = "conical";
  b.rhs_table = "[model.state_based]\nnu = 0.25\nplane = \"stress\"\n";
  b.load_steps = 1;
  const RunResult r = run_text(b.toml());
  const double ratio = strain_ratio(b, r);
  MESSAGE(fmt::format("state-based bar: strain / (sigma/E) = {:.5f}, {} ADR iterations", ratio,
                      r.summary["integrator_stats"]["iterations"].get<long>()));
  CHECK(std::abs(ratio - 1) < 0.02);
}

// A square plate with a centre pre-crack, its bottom edge held and its top edge pulled up by a
// prescribed displacement ramped over five load steps. Fixed grips always have an equilibrium,
// even once the crack has cut the plate in two. The numbers below were measured with this set-up:
// nothing breaks in the first four steps; at the fifth the tips' bonds pass s0 and the crack runs
// (328 bonds, relaxed again after every break, 49 relaxations).
TEST_CASE("quasi-static: a pre-cracked plate under fixed grips, the breaking rule, the observers at each equilibrium") {
  const std::string text = R"(
[experiment]
name = "qs_crack"
[geometry]
length = 0.04
width = 0.04
thickness = 0.001
[discretization]
dx = 1e-3
m = 3
[material]
gradient = "homogeneous"
E = 70e9
rho = 2700.0
G0 = 100.0
[model]
micromodulus = "constant"
fracture = true
[[crack]]
from = [0.012, 0.0205]
to = [0.028, 0.0205]
[[load]]
kind = "fixed"
box = [[0.0, 0.0], [0.04, 0.0005]]
[[load]]
kind = "displacement"
box = [[0.0, 0.0395], [0.04, 0.04]]
displacement = [0.0, 1.25e-5]
history = [[0.0, 0.0], [1.0, 1.0]]
[time]
integrator = "quasi_static"
end = 1.0
[time.quasi_static]
load_steps = 5
tolerance = 1e-5
)";
  const RunResult r = run_text(text);
  REQUIRE(r.exit_code == 0);
  const auto& st = r.summary["integrator_stats"];
  REQUIRE(st["residual_per_step"].size() == 5);
  for (const auto& x : st["residual_per_step"]) CHECK(x.get<double>() <= 1e-5);  // each step ends in equilibrium
  for (size_t k = 0; k < 4; ++k) {
    CHECK(st["broken_bonds_per_step"][k].get<long>() == 0);
    CHECK(st["relaxations_per_step"][k].get<long>() == 1);
  }
  // The rule: a step where bonds broke relaxes again after each break, and ends with one that
  // breaks nothing (relaxations = rounds that broke + 1).
  CHECK(st["broken_bonds_per_step"][4].get<long>() > 0);
  CHECK(st["relaxations_per_step"][4].get<long>() > 1);
  const auto& cols = r.history_columns;
  const auto col = [&](const std::string& name) {
    const auto it = std::find(cols.begin(), cols.end(), name);
    REQUIRE(it != cols.end());
    return static_cast<size_t>(it - cols.begin());
  };
  REQUIRE(r.history.size() == 6);
  // The observers ran on equilibria: the crack observer's count at the last step is what broke,
  // and the loads' work equals the strain energy up to the step where bonds broke (fixed grips,
  // linear elastic: the trapezoid rule is exact), then exceeds it by what the broken bonds took.
  CHECK(r.history[5][col("broken_bonds")] == st["broken_bonds_per_step"][4].get<double>() / 2);
  for (size_t k = 1; k < 5; ++k)
    CHECK(r.history[k][col("external_work")] == doctest::Approx(r.history[k][col("strain_energy")]).epsilon(1e-3));
  CHECK(r.history[5][col("dissipated")] > 0.1 * r.history[5][col("external_work")]);
}

TEST_CASE("quasi-static: bad input exits 2 with one line naming the key") {
  Bar b;
  const auto refused = [](const std::string& text, const std::string& key) {
    register_builtin_plugins();
    try {
      (void)load_experiment_text(text, "qs.toml");
      FAIL("accepted: " << key);
    } catch (const InputError& e) {
      CHECK(e.key() == key);
      CHECK(std::string(e.what()).find('\n') == std::string::npos);
      CHECK(contains(e.what(), "qs.toml"));
    }
  };
  const std::string good = b.toml();
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const size_t p = t.find(from);
    REQUIRE(p != std::string::npos);
    return t.replace(p, from.size(), to);
  };
  refused(with("load_steps = 2", "load_steps = 0"), "time.quasi_static.load_steps");
  refused(with("load_steps = 2", "load_steps = -3"), "time.quasi_static.load_steps");
  refused(with("tolerance = 1e-05", "tolerance = 0.0"), "time.quasi_static.tolerance");
  refused(with("tolerance = 1e-05", "tolerance = -1e-4"), "time.quasi_static.tolerance");
  refused(with("tolerance = 1e-05", "tolerance = 1e-05\nmethod = \"newton\""), "time.quasi_static.method");
  refused(good + "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.0], [0.001, 0.12]]\nvelocity = [1.0, 0.0]\n", "load[3].kind");
  refused(good + "[[load]]\nkind = \"initial_velocity\"\nbox = [[0.0, 0.0], [0.001, 0.12]]\nvelocity = [1.0, 0.0]\n",
          "load[3].kind");
  refused(good + "[[probe]]\nname = \"p\"\npoint = [0.05, 0.06]\nthreshold = 1.0\n", "probe[0].kind");
  // The command line: exit 2, one line on stderr, no output folder.
  const fs::path dir = fs::temp_directory_path() / "pdlab_qs_bad";
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_text(dir / "bad.toml", with("load_steps = 2", "load_steps = 0"));
  const int rc = shell(fmt::format("{} run {} -o {} -q 2> {}", PDLAB_EXE, quote(dir / "bad.toml"), quote(dir / "out"),
                                   quote(dir / "err.txt")));
  CHECK(rc == 2);
  CHECK(!fs::exists(dir / "out"));
  const std::string err = read_text(dir / "err.txt");
  CHECK(lines(err).size() == 1);
  CHECK(contains(err, "load_steps"));
  fs::remove_all(dir);
}
