// Crack measures (pdlab/cracks.hpp, docs/model.md sec. 9) on damage fields with known answers:
//   1. the damage front is located below one grid spacing: on a field that decays linearly, at
//      the exact crossing; on the damage band of a pre-crack lengthened by a length that is no
//      multiple of dx, the growth equals that length within dx/4, at two grid spacings;
//   2. a central crack grows at both ends: each tip's growth is measured on its own;
//   3. crack speed is a least-squares slope over the speed window: exact on a straight line, and
//      on the staircase a grid makes of steady growth within 20% of the true speed, and steadier
//      than the difference of the window's two ends;
//   4. branching is found where a Y-shaped damage band splits, and not on a straight one;
//   5. a run reports every crack and tip, labelled, in history.csv and summary.json, and a crack
//      starts at its pre-crack's length.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/cracks.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"

using namespace pdlab;

namespace {

// A plain grid of nx x ny cells of dx (no material: the measures read coordinates and damage).
Points grid(int nx, int ny, double dx) {
  Points P;
  P.nx = nx, P.ny = ny, P.dx = dx, P.n = static_cast<size_t>(nx) * ny;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) P.x.push_back((i + 0.5) * dx), P.y.push_back((j + 0.5) * dx);
  return P;
}

// A homogeneous 30 x 30 mm plate with pre-cracks (TOML [[crack]] tables), fracture on.
std::string plate(double dx, const std::string& cracks) {
  return fmt::format(
      "[experiment]\nname = \"cracks\"\n[geometry]\nlength = 0.030\nwidth = 0.030\n[discretization]\ndx = {}\nm = 3\n"
      "[material]\ngradient = \"homogeneous\"\nE = 3.2e9\nrho = 1190.0\nG0 = 20.0\n[model]\n[time]\nend = 1.0e-6\ndt = 1.0e-8\n{}",
      dx, cracks);
}

std::string crack(double x0, double y0, double x1, double y1) {
  return fmt::format("[[crack]]\nfrom = [{}, {}]\nto = [{}, {}]\n", x0, y0, x1, y1);
}

// The damage front's distance from `end` on the damage band of System S's first pre-crack.
double front_of(System& S, const Point2& end, const Point2& dir, const std::optional<Point2>& other) {
  const auto& c = S.config().cracks[0];
  const double level = S.config().output.tip_damage;
  const std::vector<uint8_t> region = crack_region(S.points(), S.damage(), level, c.from, c.to);
  const auto f = damage_front(S.points(), S.damage(), level, region, end, dir, other, S.horizon());
  REQUIRE(f.has_value());
  return f->distance;
}

}  // namespace

TEST_CASE("crack front: on a linearly decaying damage field the front is the exact crossing of tip_damage") {
  const double dx = 1e-3;
  const Points P = grid(20, 30, dx);
  // A band of damage along the columns x = 9.5 and 10.5 mm, decaying linearly in y beyond
  // y0: D = 0.6 - 0.05 (y - y0) / dx, which crosses 0.35 at y0 + 5 dx.
  for (const double y0 : {5.0e-3, 4.8e-3, 4.63e-3}) {
    CAPTURE(y0);
    std::vector<double> D(P.n, 0.0);
    for (size_t i = 0; i < P.n; ++i)
      if (std::abs(P.x[i] - 10e-3) < 0.6 * dx) D[i] = std::clamp(0.6 - 0.05 * (P.y[i] - y0) / dx, 0.0, 0.6);
    const Point2 from{10e-3, 0.0}, to{10e-3, 5e-3};
    const auto region = crack_region(P, D, 0.35, from, to);
    const auto f = damage_front(P, D, 0.35, region, to, {0.0, 1.0}, std::nullopt, 3 * dx);
    REQUIRE(f.has_value());
    CHECK(f->position[1] == doctest::Approx(y0 + 5 * dx).epsilon(1e-12));
    CHECK(std::abs(f->position[0] - 10e-3) == doctest::Approx(0.5 * dx).epsilon(1e-12));
  }
}

TEST_CASE("crack growth: a pre-crack lengthened by 2.3 mm is measured as 2.3 mm within dx/4, at dx = 0.5 and 1 mm") {
  // The damage band of a pre-crack is the band a grown crack leaves (its bonds are cut the same
  // way), so the front of a 9 + g mm crack lies g beyond that of a 9 mm one; g = 2.3 mm is no
  // multiple of either spacing, so a front snapped to grid points would miss it by up to dx/2.
  register_builtin_plugins();
  for (const double dx : {0.5e-3, 1.0e-3}) {
    CAPTURE(dx);
    System A(load_experiment_text(plate(dx, crack(0.015, 0.0, 0.015, 0.009)), "a.toml"));
    System B(load_experiment_text(plate(dx, crack(0.015, 0.0, 0.015, 0.0113)), "b.toml"));
    const double fa = front_of(A, {0.015, 0.009}, {0.0, 1.0}, std::nullopt);
    const double fb = front_of(B, {0.015, 0.009}, {0.0, 1.0}, std::nullopt);
    MESSAGE(fmt::format("dx = {} mm: measured growth {:.4f} mm", dx * 1e3, (fb - fa) * 1e3));
    CHECK(std::abs((fb - fa) - 2.3e-3) < dx / 4);
  }
}

TEST_CASE("crack growth: a central crack grows at both ends, each tip measured on its own") {
  register_builtin_plugins();
  const double dx = 0.5e-3;
  // From (10, 15) to (20, 15) mm, lengthened by 1.7 mm at the right end and 3.1 mm at the left.
  System A(load_experiment_text(plate(dx, crack(0.010, 0.015, 0.020, 0.015)), "a.toml"));
  System B(load_experiment_text(plate(dx, crack(0.0069, 0.015, 0.0217, 0.015)), "b.toml"));
  const Point2 left{0.010, 0.015}, right{0.020, 0.015};
  const double gr = front_of(B, right, {1.0, 0.0}, left) - front_of(A, right, {1.0, 0.0}, left);
  const double gl = front_of(B, left, {-1.0, 0.0}, right) - front_of(A, left, {-1.0, 0.0}, right);
  MESSAGE(fmt::format("right tip {:.4f} mm (1.7), left tip {:.4f} mm (3.1)", gr * 1e3, gl * 1e3));
  CHECK(std::abs(gr - 1.7e-3) < dx / 4);
  CHECK(std::abs(gl - 3.1e-3) < dx / 4);
}

TEST_CASE("crack speed: the least-squares slope is exact on a line and steadier than a two-point difference on a staircase") {
  std::deque<std::pair<double, double>> line;
  for (int k = 0; k < 5; ++k) line.emplace_back(k * 1e-6, 2e-3 + 450.0 * k * 1e-6);
  CHECK(least_squares_slope(line) == doctest::Approx(450.0).epsilon(1e-12));
  // Steady growth at 300 m/s sampled every 1 us, as a grid of 0.5 mm reports it: the length
  // moves in whole steps of 0.5 mm. Windows of 5 samples (4 us).
  const double v = 300.0, h = 0.5e-3;
  double ls_lo = 1e30, ls_hi = 0, d_lo = 1e30, d_hi = 0;
  for (int start = 0; start < 40; ++start) {
    std::deque<std::pair<double, double>> w;
    for (int k = start; k < start + 5; ++k) w.emplace_back(k * 1e-6, h * std::floor(v * k * 1e-6 / h));
    const double ls = least_squares_slope(w);
    const double two = (w.back().second - w.front().second) / (w.back().first - w.front().first);
    ls_lo = std::min(ls_lo, ls), ls_hi = std::max(ls_hi, ls), d_lo = std::min(d_lo, two), d_hi = std::max(d_hi, two);
  }
  MESSAGE(fmt::format("least squares {:.0f}..{:.0f} m/s, two-point {:.0f}..{:.0f} m/s (true 300)", ls_lo, ls_hi, d_lo, d_hi));
  CHECK(ls_lo > 0.8 * v);
  CHECK(ls_hi < 1.2 * v);
  CHECK(ls_hi - ls_lo < d_hi - d_lo);
  CHECK(least_squares_slope({{0.0, 1.0}}) == 0.0);
}

TEST_CASE("crack branching: found where a Y-shaped damage band splits, not on a straight band") {
  const double dx = 0.25e-3, delta = 0.75e-3;
  const Points P = grid(160, 160, dx);
  const Point2 end{20e-3, 5e-3}, dir{0.0, 1.0};
  // Bands 2 dx wide: a stem from the tip end up to y = 15 mm, then two arms at +-30 degrees.
  const Point2 split{20e-3, 15e-3};
  const auto band = [&](const Point2& a, const Point2& b) {
    std::vector<double> D(P.n, 0.0);
    const double vx = b[0] - a[0], vy = b[1] - a[1], l2 = vx * vx + vy * vy;
    for (size_t i = 0; i < P.n; ++i) {
      const double t = std::clamp(((P.x[i] - a[0]) * vx + (P.y[i] - a[1]) * vy) / l2, 0.0, 1.0);
      if (std::hypot(a[0] + t * vx - P.x[i], a[1] + t * vy - P.y[i]) <= dx) D[i] = 0.6;
    }
    return D;
  };
  const auto merge = [](std::vector<double> a, const std::vector<double>& b) {
    for (size_t i = 0; i < a.size(); ++i) a[i] = std::max(a[i], b[i]);
    return a;
  };
  const double arm = 14e-3, s30 = 0.5, c30 = std::sqrt(3.0) / 2;
  const std::vector<double> stem = merge(band({20e-3, 0.0}, end), band(end, split));
  const std::vector<double> Y = merge(merge(stem, band(split, {split[0] + arm * s30, split[1] + arm * c30})),
                                      band(split, {split[0] - arm * s30, split[1] + arm * c30}));
  const auto region_y = crack_region(P, Y, 0.35, {20e-3, 0.0}, end);
  const auto b = branch_point(P, region_y, end, dir, std::nullopt, delta);
  REQUIRE(b.has_value());
  const double bin = std::max(2 * dx, delta);
  MESSAGE(fmt::format("branch found at ({:.2f}, {:.2f}) mm; split at (20, 15) mm", (*b)[0] * 1e3, (*b)[1] * 1e3));
  CHECK(std::hypot((*b)[0] - split[0], (*b)[1] - split[1]) < 3 * bin);
  const std::vector<double> straight = merge(stem, band(split, {20e-3, 30e-3}));
  CHECK_FALSE(branch_point(P, crack_region(P, straight, 0.35, {20e-3, 0.0}, end), end, dir, std::nullopt, delta).has_value());
}

TEST_CASE("crack observer: every crack and tip in history.csv and summary.json; a crack starts at its pre-crack's length") {
  register_builtin_plugins();
  // An edge crack (one tip) and a central crack (two tips), 0.5 mm grid, a short pull.
  const std::string text = plate(0.5e-3, crack(0.005, 0.0, 0.005, 0.009) + crack(0.012, 0.020, 0.022, 0.020)) +
                           "[[load]]\nkind = \"traction\"\nedge = \"top\"\ntraction = [0.0, 1.0e6]\n"
                           "[output]\nhistory_interval = 0.25e-6\n";
  RunOptions opt;
  opt.quiet = true;  // no out_dir: in memory
  const RunResult r = run_experiment(load_experiment_text(text, "cracks.toml"), opt);
  REQUIRE(r.exit_code == kExitOk);
  const auto& cols = r.history_columns;
  for (const char* name : {"crack0_length", "crack0_tip0_x", "crack0_tip0_growth", "crack0_tip0_speed", "crack1_length",
                           "crack1_tip0_y", "crack1_tip1_x", "crack1_tip1_speed", "dissipated"})
    CHECK_MESSAGE(std::find(cols.begin(), cols.end(), name) != cols.end(), name);
  CHECK(std::find(cols.begin(), cols.end(), "crack0_tip1_x") == cols.end());  // an edge crack has one tip
  const size_t l0 = static_cast<size_t>(std::find(cols.begin(), cols.end(), "crack0_length") - cols.begin());
  const size_t l1 = static_cast<size_t>(std::find(cols.begin(), cols.end(), "crack1_length") - cols.begin());
  REQUIRE(!r.history.empty());
  CHECK(r.history[0][0] == 0.0);
  CHECK(r.history[0][l0] == doctest::Approx(0.009).epsilon(1e-12));
  CHECK(r.history[0][l1] == doctest::Approx(0.010).epsilon(1e-12));
  const auto& cracks = r.summary["crack"]["cracks"];
  REQUIRE(cracks.size() == 2);
  CHECK(cracks[0]["tips"].size() == 1);
  CHECK(cracks[1]["tips"].size() == 2);
  CHECK(cracks[0]["length0"] == doctest::Approx(0.009));
  for (const auto& c : cracks)
    for (const auto& t : c["tips"]) {
      CHECK(t["growth"].get<double>() >= 0.0);
      CHECK(t["G0"].get<double>() == doctest::Approx(20.0));
      CHECK(c["length"].get<double>() >= c["length0"].get<double>());
    }
}
