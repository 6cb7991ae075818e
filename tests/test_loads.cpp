// Loads as plugins (models/load/*.cpp) and the energy account (framework/src/observers/energy.cpp):
//   1. every load kind does the work it should: in an elastic run (fracture off) of each kind,
//      kinetic + strain energy stays within 1% of the work of the loads + the initial energy
//      (energy conservation of the continuum; velocity Verlet's error is far below that at a
//      quarter of the stable step);
//   2. a prescribed motion follows its path exactly (u and v at every step end), a fixed support
//      does not move, an initial velocity is the initial energy;
//   3. a run with fracture dissipates at least the energy its broken bonds held at breaking
//      (1/2 c s0^2 |xi| beta V_i V_j per pair: every bond breaks at s >= s0);
//   4. bad load tables are one-line errors naming the key;
//   5. loads per point: a pressure profile's total force is its integral x thickness, and a
//      block on springs oscillates at omega = sqrt(k / rho), the spring entering the stable step.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

// A 20 x 10 mm homogeneous plate (c_P = sqrt(9E/8 rho) = 3000 m/s), dx = 0.5 mm, fracture off,
// 10 us at a quarter of the stable step, history every 0.25 us; `loads` its [[load]] tables.
std::string plate(const std::string& loads, bool fracture = false, const std::string& extra = "") {
  return fmt::format(
      "[experiment]\nname = \"loads\"\n[geometry]\nlength = 0.020\nwidth = 0.010\nthickness = 0.001\n"
      "[discretization]\ndx = 0.5e-3\nm = 3\n[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\nG0 = 50.0\n"
      "[model]\nfracture = {}\n[time]\nend = 10.0e-6\nsafety = 0.25\n[output]\nhistory_interval = 0.25e-6\n{}{}",
      fracture ? "true" : "false", extra, loads);
}

struct Balance {
  RunResult r;
  double worst = 0;  // max over samples of |K + U + S - (W + E0)| / (W + E0), where W + E0 > 5% of its end value
};

Balance run_balance(const std::string& text) {
  register_builtin_plugins();
  RunOptions opt;
  opt.quiet = true;
  Balance b;
  b.r = run_experiment(load_experiment_text(text, "loads.toml"), opt);
  REQUIRE_MESSAGE(b.r.exit_code == kExitOk, b.r.summary.value("message", std::string()));
  const auto& cols = b.r.history_columns;
  const auto col = [&](const char* n) { return static_cast<size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin()); };
  const size_t K = col("kinetic_energy"), U = col("strain_energy"), S = col("spring_energy"), W = col("external_work");
  REQUIRE(S < cols.size());
  const double E0 = b.r.summary["energy"]["initial"].get<double>();
  const double in_end = b.r.history.back()[W] + E0;
  REQUIRE(in_end > 0);
  for (const auto& row : b.r.history) {
    const double in = row[W] + E0;
    if (in > 0.05 * in_end) b.worst = std::max(b.worst, std::abs(row[K] + row[U] + row[S] - in) / in);
  }
  return b;
}

// The one-line error a plate with these [[load]] tables gives at set-up; "" where it sets up.
std::string error_of(const std::string& loads) {
  try {
    System S(load_experiment_text(plate(loads), "bad.toml"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("loads: kinetic + strain energy stays within 1% of work + initial energy, for every load kind") {
  struct Case {
    const char* name;
    std::string loads;
  };
  const std::vector<Case> cases = {
      {"traction", "[[load]]\nkind = \"traction\"\nedge = \"top\"\nspan = [0.005, 0.015]\ntraction = [0.0, -2.0e6]\n"
                   "history = [[0.0, 0.0], [1.0e-6, 1.0]]\n"},
      {"velocity", "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.0], [0.001, 0.010]]\nvelocity = [1.0, 0.0]\n"
                   "history = [[0.0, 0.0], [1.0e-6, 1.0]]\n"},
      {"velocity, starting at speed", "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.0], [0.001, 0.010]]\nvelocity = [1.0, 0.0]\n"},
      {"displacement", "[[load]]\nkind = \"displacement\"\nbox = [[0.019, 0.0], [0.020, 0.010]]\ndisplacement = [2.0e-6, 0.0]\n"
                       "history = [[0.0, 0.0], [4.0e-6, 1.0]]\n"},
      {"fixed + body force", "[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.020, 0.001]]\n"
                             "[[load]]\nkind = \"body_force\"\nbox = [[0.0, 0.0], [0.020, 0.010]]\nforce = [0.0, -1.0e9]\n"
                             "history = [[0.0, 0.0], [1.0e-6, 1.0]]\n"},
      {"initial velocity", "[[load]]\nkind = \"initial_velocity\"\nbox = [[0.008, 0.003], [0.012, 0.007]]\nvelocity = [0.0, 2.0]\n"},
      {"fixed x only + traction", "[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.0005, 0.010]]\ncomponents = [\"x\"]\n"
                                  "[[load]]\nkind = \"traction\"\nedge = \"right\"\ntraction = [1.0e6, 0.0]\n"},
      {"pressure profile", "[[load]]\nkind = \"pressure_profile\"\nedge = \"top\"\n"
                           "profile = [[0.002, 0.0], [0.008, 3.0e6], [0.0123, 1.0e6]]\nhistory = [[0.0, 0.0], [1.0e-6, 1.0]]\n"},
      {"spring + traction", "[[load]]\nkind = \"spring\"\nbox = [[0.0, 0.0], [0.020, 0.002]]\nstiffness = 1.0e15\n"
                            "[[load]]\nkind = \"traction\"\nedge = \"top\"\ntraction = [0.5e6, -1.0e6]\n"
                            "history = [[0.0, 0.0], [1.0e-6, 1.0]]\n"},
      {"spring in y + initial velocity", "[[load]]\nkind = \"spring\"\nbox = [[0.0, 0.0], [0.020, 0.010]]\n"
                                         "stiffness = 2.0e15\ncomponents = [\"y\"]\n"
                                         "[[load]]\nkind = \"initial_velocity\"\nbox = [[0.008, 0.003], [0.012, 0.007]]\n"
                                         "velocity = [1.0, 2.0]\n"},
  };
  for (const auto& c : cases) {
    const std::string name = c.name;
    CAPTURE(name);
    const Balance b = run_balance(plate(c.loads));
    MESSAGE(fmt::format("{}: work {:.4e} J, initial {:.4e} J, worst |K + U + spring - (W + E0)| / (W + E0) = {:.2e}", c.name,
                        b.r.summary["energy"]["external_work"].get<double>(), b.r.summary["energy"]["initial"].get<double>(),
                        b.worst));
    CHECK(b.worst < 0.01);
  }
}

TEST_CASE("loads: a prescribed motion is followed exactly, a support stays put, an initial velocity is initial energy") {
  register_builtin_plugins();
  const auto final_state = [](const std::string& text) {
    std::vector<double> state;
    std::vector<double> y;
    RunOptions opt;
    opt.quiet = true;
    opt.on_finish = [&](const System& S) {
      state = S.state().y();
      y = S.points().y;
    };
    const RunResult r = run_experiment(load_experiment_text(text, "loads.toml"), opt);
    REQUIRE(r.exit_code == kExitOk);
    return std::make_tuple(r, state, y);
  };
  SUBCASE("displacement: u = d x factor(t), v = d x factor'(t) on every point of the box, at the end") {
    const auto [r, st, y] = final_state(plate("[[load]]\nkind = \"displacement\"\nbox = [[0.019, 0.0], [0.020, 0.010]]\n"
                                              "displacement = [2.0e-6, -1.0e-6]\nhistory = [[0.0, 0.0], [20.0e-6, 1.0]]\n"));
    const size_t n = st.size() / 4;
    size_t held = 0;
    for (size_t i = 0; i < n; ++i) {
      if ((i % 40) < 38) continue;  // the two right-most columns, x = 19.25 and 19.75 mm
      ++held;
      CHECK(st[2 * i] == doctest::Approx(2.0e-6 * 0.5).epsilon(1e-12));  // factor(10 us) = 0.5
      CHECK(st[2 * i + 1] == doctest::Approx(-1.0e-6 * 0.5).epsilon(1e-12));
      CHECK(st[2 * n + 2 * i] == doctest::Approx(2.0e-6 / 20.0e-6).epsilon(1e-12));
    }
    CHECK(held == 40);
  }
  SUBCASE("fixed: the held components never move; the free ones do") {
    const auto [r, st, y] = final_state(plate("[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.020, 0.001]]\ncomponents = [\"y\"]\n"
                                              "[[load]]\nkind = \"traction\"\nedge = \"top\"\ntraction = [1.0e6, -1.0e6]\n"));
    const size_t n = st.size() / 4;
    double moved_x = 0;
    for (size_t i = 0; i < n; ++i)
      if (y[i] < 0.001) {
        CHECK(st[2 * i + 1] == 0.0);
        CHECK(st[2 * n + 2 * i + 1] == 0.0);
        moved_x = std::max(moved_x, std::abs(st[2 * i]));
      }
    CHECK(moved_x > 0);
    CHECK(r.summary["energy"]["external_work"].get<double>() > 0);
  }
  SUBCASE("initial velocity: E0 = 1/2 m v^2 of the box's points, and no work") {
    const auto [r, st, y] = final_state(plate("[[load]]\nkind = \"initial_velocity\"\nbox = [[0.008, 0.003], [0.012, 0.007]]\n"
                                              "velocity = [0.0, 2.0]\n"));
    const double m = 1000.0 * 0.5e-3 * 0.5e-3 * 0.001;  // rho dx^2 h per point
    const double points = 8 * 8;  // cell centres 8.25 .. 11.75 mm by 3.25 .. 6.75 mm
    CHECK(r.summary["energy"]["initial"].get<double>() == doctest::Approx(0.5 * m * 4.0 * points).epsilon(1e-12));
    CHECK(r.summary["energy"]["external_work"].get<double>() == 0.0);
  }
}

TEST_CASE("loads: a run with fracture dissipates at least the energy its broken bonds held at breaking") {
  register_builtin_plugins();
  // A 20 x 10 mm plate with a 3 mm edge crack, its top pulled up at 2 m/s and its bottom held.
  const std::string loads =
      "[[crack]]\nfrom = [0.010, 0.0]\nto = [0.010, 0.003]\n"
      "[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.020, 0.0005]]\n"
      "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.0095], [0.020, 0.010]]\nvelocity = [0.0, 2.0]\n"
      "history = [[0.0, 0.0], [1.0e-6, 1.0]]\n";
  double held = 0;
  size_t broken_pairs = 0;
  RunOptions opt;
  opt.quiet = true;
  opt.on_finish = [&](const System& S) {
    const auto& cv = test::bond_array(S, "micromodulus_volume");
    const auto& s0 = test::bond_array(S, "critical_stretch");
    const BondFamily& B = S.bonds();
    const System fresh(S.config());  // the pre-cracks alone
    for (size_t i = 0; i < S.n(); ++i)
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
        if (B.broken[k] && !fresh.bonds().broken[k]) held += 0.25 * cv[k] * s0[k] * s0[k] * B.len[k] * S.points().vol[i], ++broken_pairs;
  };
  const RunResult r = run_experiment(load_experiment_text(plate(loads, true, ""), "frac.toml"), opt);
  REQUIRE(r.exit_code == kExitOk);
  const double dissipated = r.summary["energy"]["dissipated"].get<double>();
  MESSAGE(fmt::format("{} broken directed bonds held {:.4e} J at breaking; dissipated {:.4e} J; work {:.4e} J", broken_pairs,
                      held, dissipated, r.summary["energy"]["external_work"].get<double>()));
  REQUIRE(broken_pairs > 100);
  CHECK(dissipated >= held);
}

TEST_CASE("loads: the Kalthoff-Winkler edge impact (a prescribed velocity) runs through, its work counted") {
  // experiments/kalthoff_winkler.toml on a coarse grid (dx = 2 mm, 30 us): a velocity-driven scene
  // with fracture must complete, and its energy account must close: the work of the driven edge
  // is what the plate holds as kinetic and strain energy plus what the broken bonds took, so
  // dissipated = W - K - U lies between 0 and W (energy conservation with dissipation only).
  register_builtin_plugins();
  RunOptions opt;
  opt.quiet = true;
  const RunResult r = run_experiment(
      load_experiment(std::string(PDLAB_SOURCE_DIR) + "/experiments/kalthoff_winkler.toml",
                      {"discretization.dx=2.0e-3", "time.dt=0.25e-6", "time.end=30.0e-6", "output.snapshots=[]",
                       "output.history_interval=1.0e-6"}),
      opt);
  REQUIRE_MESSAGE(r.exit_code == kExitOk, r.summary.value("message", std::string()));
  const auto& e = r.summary["energy"];
  const double W = e["external_work"].get<double>(), D = e["dissipated"].get<double>();
  MESSAGE(fmt::format("Kalthoff-Winkler, dx = 2 mm: work {:.4e} J, dissipated {:.4e} J, broken bonds {}", W, D,
                      r.summary["broken_bonds"].dump()));
  CHECK(W > 0);
  CHECK(D >= 0);
  CHECK(D < W);
  CHECK(r.summary["broken_bonds"].get<double>() > 0);
}

TEST_CASE("loads: bad load tables are one-line errors naming the key") {
  register_builtin_plugins();
  CHECK(test::contains(error_of("[[load]]\nkind = \"fixd\"\nbox = [[0.0, 0.0], [0.02, 0.001]]\n"), "did you mean \"fixed\""));
  CHECK(test::contains(error_of("[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.02, 0.001]]\ncomponents = [\"z\"]\n"),
                       "load[0].components"));
  CHECK(test::contains(error_of("[[load]]\nkind = \"displacement\"\nbox = [[0.0, 0.0], [0.02, 0.001]]\n"),
                       "load[0].displacement"));
  CHECK(test::contains(error_of("[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.02, 0.001]]\n"
                                "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.0], [0.02, 0.0005]]\nvelocity = [1.0, 0.0]\n"),
                       "an earlier load prescribes too"));
  CHECK(test::contains(error_of("[[load]]\nkind = \"body_force\"\nbox = [[0.0101, 0.0051], [0.0102, 0.0052]]\nforce = [0.0, 1.0]\n"),
                       "the load selects no points"));
}

TEST_CASE("loads: a pressure profile's total force is the profile's integral x thickness") {
  register_builtin_plugins();
  // Top edge, p(s) = 0 at s = 2 mm rising linearly to 3 MPa at 8 mm, then down to 1 MPa at
  // 12.3 mm (inside a cell), zero outside [2, 12.3] mm. Analytic integral: 6 mm x 1.5 MPa +
  // 4.3 mm x 2 MPa = 17600 Pa m; x h = 1 mm: 17.6 N, pushing down (into the plate).
  System S(load_experiment_text(plate("[[load]]\nkind = \"pressure_profile\"\nedge = \"top\"\n"
                                      "profile = [[0.002, 0.0], [0.008, 3.0e6], [0.0123, 1.0e6]]\n"),
                                "pressure.toml"));
  std::vector<double> a(2 * S.n(), 0.0);
  S.acceleration(0.0, S.u(), a.data());  // u = 0: the bonds carry no force, a is the load's alone
  const auto& P = S.points();
  double Fx = 0, Fy = 0, outside = 0, at_5_25mm = 0;
  for (size_t i = 0; i < S.n(); ++i) {
    const double m = P.rho[i] * P.vol[i];
    Fx += m * a[2 * i], Fy += m * a[2 * i + 1];
    if (P.x[i] > 0.0123 + 0.5e-3 || P.x[i] < 0.002 || P.y[i] < 0.0095) outside = std::max(outside, std::abs(a[2 * i + 1]));
    if (std::abs(P.x[i] - 0.00525) < 1e-9 && P.y[i] > 0.0095) at_5_25mm = m * a[2 * i + 1];
  }
  CHECK(Fx == 0.0);
  CHECK(Fy == doctest::Approx(-17.6).epsilon(1e-12));
  CHECK(outside == 0.0);  // zero outside the profile's range and off the outer layer
  // p is linear over the cell [5, 5.5] mm: its force is p(5.25 mm) dx h = 1.625 MPa x 0.5 mm x 1 mm.
  CHECK(at_5_25mm == doctest::Approx(-1.625e6 * 0.5e-3 * 0.001).epsilon(1e-12));
  // The work of the load is counted as a traction's: F . v over its points.
  std::vector<double> v(2 * S.n(), 0.0);
  for (size_t i = 0; i < S.n(); ++i) v[2 * i + 1] = -2.0;  // a rigid motion downwards at 2 m/s
  CHECK(S.load_power(0.0, v.data()) == doctest::Approx(17.6 * 2.0).epsilon(1e-12));
}

namespace {
// A block of the plate on springs over all of it, set moving rigidly at 1 m/s along x: every
// point obeys rho u'' = -k u (the bonds stay unstretched), so u = (v0 / omega) sin(omega t),
// omega = sqrt(k / rho) (a mass on a spring). `time` the [time] keys.
std::string spring_block(double k, const std::string& time) {
  return fmt::format(
      "[experiment]\nname = \"springs\"\n[geometry]\nlength = 0.020\nwidth = 0.010\nthickness = 0.001\n"
      "[discretization]\ndx = 0.5e-3\nm = 3\n[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\nG0 = 50.0\n"
      "[model]\nfracture = false\n[time]\n{}\n[output]\nhistory_interval = 0.25e-6\n"
      "[[load]]\nkind = \"spring\"\nbox = [[0.0, 0.0], [0.020, 0.010]]\nstiffness = {:.17g}\n"
      "[[load]]\nkind = \"initial_velocity\"\nbox = [[0.0, 0.0], [0.020, 0.010]]\nvelocity = [1.0, 0.0]\n",
      time, k);
}
}  // namespace

TEST_CASE("loads: a block on springs oscillates with omega = sqrt(k / rho), its energy balanced") {
  register_builtin_plugins();
  const double rho = 1000.0, T = 4.0e-6, omega = 2 * M_PI / T, k = rho * omega * omega, v0 = 1.0, end = 10.0e-6;
  std::vector<double> state;
  RunOptions opt;
  opt.quiet = true;
  opt.on_finish = [&](const System& S) { state = S.state().y(); };
  const std::string text = spring_block(k, fmt::format("end = {}\nsafety = 0.25", end));
  const RunResult r = run_experiment(load_experiment_text(text, "springs.toml"), opt);
  REQUIRE_MESSAGE(r.exit_code == kExitOk, r.summary.value("message", std::string()));
  const size_t n = state.size() / 4;
  // Rigid: every point has the first one's displacement and velocity, exactly.
  for (size_t i = 1; i < n; ++i) {
    CHECK(state[2 * i] == state[0]);
    CHECK(state[2 * n + 2 * i] == state[2 * n]);
  }
  // The phase at the end, theta = atan2(omega u, v), is omega_num t (mod 2 pi); the measured period
  // 2 pi t / (theta + 2 pi j) against T. Velocity Verlet's step for u'' = -omega^2 u is a linear
  // map of determinant 1 and trace 2 - (omega dt)^2, so it turns by omega_h dt with
  // cos(omega_h dt) = 1 - (omega dt)^2 / 2: a frequency (omega dt)^2 / 24 too high; it keeps
  // v^2 + omega^2 (1 - (omega dt)^2 / 4) u^2, so u's amplitude is at most (omega dt)^2 / 8 off.
  // Here omega dt = 0.06: 1.6e-4 and 5e-4.
  const double u = state[0], v = state[2 * n];
  double theta = std::atan2(omega * u, v);
  if (theta < 0) theta += 2 * M_PI;
  const double turns = std::round((omega * end - theta) / (2 * M_PI));
  const double T_measured = 2 * M_PI * end / (theta + 2 * M_PI * turns);
  const double amplitude = std::hypot(u, v / omega);
  MESSAGE(fmt::format("omega dt = {:.3g}: period {:.6e} s against 2 pi / omega = {:.6e} s; amplitude {:.6e} m against "
                      "v0 / omega = {:.6e} m", omega * r.summary["dt"].get<double>(), T_measured, T, amplitude, v0 / omega));
  CHECK(omega * r.summary["dt"].get<double>() < 0.1);
  CHECK(T_measured == doctest::Approx(T).epsilon(5e-4));
  CHECK(amplitude == doctest::Approx(v0 / omega).epsilon(1e-3));
  // Energy: K + U + spring = E0 (no work: the springs' force is not external), within 1% as the
  // other loads; the spring energy reported is 1/2 k u^2 V summed, the strain energy zero.
  const auto& e = r.summary["energy"];
  const double V = 0.020 * 0.010 * 0.001;
  CHECK(e["external_work"].get<double>() == 0.0);
  CHECK(e["spring"].get<double>() == doctest::Approx(0.5 * k * u * u * V).epsilon(1e-9));
  CHECK(e["initial"].get<double>() == doctest::Approx(0.5 * rho * V * v0 * v0).epsilon(1e-12));
  CHECK(std::abs(e["dissipated"].get<double>()) < 0.01 * e["initial"].get<double>());
  const auto& cols = r.history_columns;
  const size_t K = static_cast<size_t>(std::find(cols.begin(), cols.end(), "kinetic_energy") - cols.begin());
  const size_t Sp = static_cast<size_t>(std::find(cols.begin(), cols.end(), "spring_energy") - cols.begin());
  REQUIRE(Sp < cols.size());
  double worst = 0, most_spring = 0;
  for (const auto& row : r.history) {
    worst = std::max(worst, std::abs(row[K] + row[Sp] - e["initial"].get<double>()) / e["initial"].get<double>());
    most_spring = std::max(most_spring, row[Sp]);
  }
  CHECK(worst < 0.01);
  CHECK(most_spring > 0.9 * e["initial"].get<double>());  // the energy goes back and forth between K and the springs
}

TEST_CASE("loads: a spring enters the stable step (dt = sqrt(2 rho / (sum_j C_ij V_j + k / 2)))") {
  register_builtin_plugins();
  const double rho = 1000.0;
  // The bonds' own estimate, without the spring.
  const System bare(load_experiment_text(plate(""), "bare.toml"));
  const double dt_bonds = bare.stable_dt();
  // Springs stiff enough that the oscillator's bound 2 / omega is 0.3 x the bonds' step.
  const double omega = 2.0 / (0.3 * dt_bonds), k = rho * omega * omega;
  const System S(load_experiment_text(spring_block(k, "end = 2.0e-6\nsafety = 1.0"), "springs.toml"));
  std::vector<double> ksum;
  S.model().rhs().stiffness_sum(ksum);
  double expect = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < S.n(); ++i) expect = std::min(expect, std::sqrt(2 * S.points().rho[i] / (ksum[i] + 0.5 * k)));
  CHECK(S.stable_dt() == expect);
  CHECK(S.stable_dt() < 2.0 / omega);
  CHECK(S.stable_dt() > 0.9 * 2.0 / omega);  // the springs dominate
  // The rigid mode is a lone oscillator: a run at 0.9 x the estimate (omega dt = 1.7) is stable, and
  // one at 0.9 x the bonds' step (omega dt = 6 > 2) is refused, and blows up where allowed. (At
  // omega dt near 2, velocity Verlet's K + spring swings by up to 1 / (1 - (omega dt)^2 / 4) x the
  // initial energy, as it keeps v^2 + omega^2 (1 - (omega dt)^2 / 4) u^2: here 4 x, within
  // energy_bound.)
  RunOptions opt;
  opt.quiet = true;
  const RunResult ok = run_experiment(load_experiment_text(spring_block(k, "end = 2.0e-6\nsafety = 0.9"), "a.toml"), opt);
  CHECK(ok.exit_code == kExitOk);
  const std::string fast = fmt::format("end = 2.0e-6\ndt = {:.17g}", 0.9 * dt_bonds);
  std::string refused;
  try {
    run_experiment(load_experiment_text(spring_block(k, fast), "b.toml"), opt);
  } catch (const InputError& e) {
    refused = e.what();
  }
  CHECK(test::contains(refused, "allow_unstable"));
  const RunResult blown = run_experiment(load_experiment_text(spring_block(k, fast + "\nallow_unstable = true"), "c.toml"), opt);
  CHECK(blown.exit_code == kExitUnstable);
}

TEST_CASE("loads: bad pressure_profile and spring tables are one-line errors naming the key") {
  register_builtin_plugins();
  const std::string pp = "[[load]]\nkind = \"pressure_profile\"\nedge = \"top\"\n";
  CHECK(test::contains(error_of(pp + "profile = [[0.002, 1.0]]\n"), "load[0].profile"));
  CHECK(test::contains(error_of(pp + "profile = [[0.004, 1.0], [0.002, 1.0]]\n"), "strictly increasing"));
  CHECK(test::contains(error_of(pp + "profile = [[0.0, 1.0], [0.03, 1.0]]\n"), "expected positions s in [0, 0.02] m"));
  CHECK(test::contains(error_of(pp + "profile = [[0.0, 1.0], [0.01, nan]]\n"), "expected finite"));
  CHECK(test::contains(error_of("[[load]]\nkind = \"pressure_profile\"\nedge = \"up\"\nprofile = [[0.0, 1.0], [0.01, 1.0]]\n"),
                       "load[0].edge"));
  CHECK(test::contains(error_of(pp), "load[0].profile"));
  const std::string sp = "[[load]]\nkind = \"spring\"\nbox = [[0.0, 0.0], [0.02, 0.001]]\n";
  CHECK(test::contains(error_of(sp), "load[0].stiffness"));
  CHECK(test::contains(error_of(sp + "stiffness = 0.0\n"), "load[0].stiffness"));
  CHECK(test::contains(error_of(sp + "stiffness = 1.0e12\ncomponents = []\n"), "load[0].components"));
  CHECK(test::contains(error_of(sp + "stiffness = 1.0e12\ncomponents = [\"z\"]\n"), "load[0].components"));
  CHECK(test::contains(error_of("[[load]]\nkind = \"spring\"\nbox = [[0.03, 0.0], [0.04, 0.001]]\nstiffness = 1.0\n"),
                       "load[0].box"));
}
