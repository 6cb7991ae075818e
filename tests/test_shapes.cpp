// Bodies of any shape on the lattice (shapes.hpp): a rectangle given as a polygon is the grid
// rectangle bit for bit; cut boundary volumes add up to the exact area; a plane wave crosses a
// polygon-bounded strip at the rectangle's speed; the energy balance holds on a curved body; a
// region traction's total force is traction x boundary length x thickness; regions select
// no_fail points and materials; bad shapes and regions are refused with one line.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/load_helpers.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"
#include "plane_pulse.hpp"
#include "test_util.hpp"

using namespace pdlab;
using namespace pdlab::test;

namespace {

// An experiment with `geometry` as its [geometry] table's body (and any further tables),
// homogeneous (E = 8 GPa, rho = 1000 kg/m^3: c_P = sqrt(9E/8 rho) = 3000 m/s in plane stress),
// `extra` appended (regions, loads, cracks, [output]).
std::string scene(const std::string& geometry, double dx, const std::string& extra, bool fracture = false,
                  const std::string& discretization = "") {
  return fmt::format("[experiment]\nname = \"shape\"\n[geometry]\nthickness = 0.001\n{}\n[discretization]\ndx = {}\nm = 3\n{}\n"
                     "[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\nG0 = 50.0\n"
                     "[model]\nfracture = {}\n[time]\nend = 10.0e-6\nsafety = 0.25\n{}",
                     geometry, dx, discretization, fracture ? "true" : "false", extra);
}

ExperimentConfig load(const std::string& text) {
  register_builtin_plugins();
  return load_experiment_text(text, "t.toml");
}

double area_of(const std::string& text) {
  Points P;
  build_lattice(load(text), P);
  return body_area(P);
}

size_t count_of(const std::string& text) {
  Points P;
  build_lattice(load(text), P);
  return P.n;
}

// The InputError loading (and, with `build`, setting up) `text` gives; fails if none.
InputError error_of(const std::string& text, bool build = false) {
  try {
    const ExperimentConfig c = load(text);
    if (build) System S(c);
  } catch (const InputError& e) {
    return e;
  }
  FAIL("no InputError");
  return InputError("", 0, "", "");
}

}  // namespace

TEST_CASE("shapes: a rectangle given as a polygon gives the grid rectangle's points and answers bit for bit") {
  // A graded, edge-cracked 20 x 10 mm plate under a top-edge traction, fracture on, 10 us.
  const std::string rest =
      "[[crack]]\nfrom = [0.010, 0.0]\nto = [0.010, 0.003]\n"
      "[[load]]\nkind = \"traction\"\nedge = \"top\"\nspan = [0.007, 0.013]\ntraction = [0.0, -40.0e6]\n"
      "history = [[0.0, 0.0], [1.0e-6, 1.0]]\n[output]\nsnapshots = [5.0e-6, 10.0e-6]\n"
      "fields = [\"damage\", \"displacement\", \"velocity\", \"strain_energy_density\"]\nhistory_interval = 0.5e-6\n";
  const std::string rect = scene("length = 0.020\nwidth = 0.010", 0.5e-3, rest, true);
  const std::string poly =
      scene("shape = \"polygon\"\nvertices = [[0.0, 0.0], [0.0, 0.010], [0.020, 0.010], [0.020, 0.0]]", 0.5e-3, rest, true);
  CHECK(load(rect).geometry.plain());  // the grid as it always was, without the lattice map
  CHECK_FALSE(load(poly).geometry.plain());
  RunOptions opt;
  opt.quiet = true;
  std::vector<double> xr, xp;
  opt.on_finish = [&](const System& S) { xr = S.points().x; };
  const RunResult a = run_experiment(load(rect), opt);
  opt.on_finish = [&](const System& S) { xp = S.points().x; };
  const RunResult b = run_experiment(load(poly), opt);
  REQUIRE(a.exit_code == kExitOk);
  REQUIRE(b.exit_code == kExitOk);
  CHECK(xr == xp);
  CHECK(a.coordinates == b.coordinates);
  REQUIRE(a.snapshots.size() == b.snapshots.size());
  for (size_t k = 0; k < a.snapshots.size(); ++k)
    for (const auto& [name, f] : a.snapshots[k].fields) CHECK_MESSAGE(f == b.snapshots[k].fields.at(name), name);
  CHECK(a.history == b.history);
  CHECK(a.summary["energy"] == b.summary["energy"]);
  CHECK(a.summary["crack"] == b.summary["crack"]);
  CHECK(a.summary["grid"] == b.summary["grid"]);
  CHECK(a.summary["broken_bonds"] == b.summary["broken_bonds"]);
  CHECK(a.summary["crack"]["cracks"][0]["length"].get<double>() > 0.003);  // it did crack
}

TEST_CASE("shapes: cut volumes add up to the exact area within 1e-3 at 20 points per radius; full cells count area / dx^2 within 1%") {
  const double R = 0.010, dx = R / 20;
  struct Case {
    const char* name;
    std::string geometry;
    double area;  // exact [m^2]
  };
  const double pi = std::numbers::pi;
  const std::vector<Case> cases = {
      {"circle", "shape = \"circle\"\ncenter = [0.013, 0.011]\nradius = 0.010", pi * R * R},
      {"annulus", "shape = \"annulus\"\ncenter = [0.0, 0.0]\ninner_radius = 0.005\nouter_radius = 0.010",
       pi * (R * R - 0.25 * R * R)},
      {"plate with a hole", "length = 0.060\nwidth = 0.040\n[[geometry.subtract]]\nshape = \"circle\"\ncenter = [0.0301, 0.0197]\nradius = 0.010",
       0.060 * 0.040 - pi * R * R},
      {"rotated ellipse", "shape = \"ellipse\"\ncenter = [0.02, 0.02]\nsemi_axes = [0.015, 0.010]\nrotation = 0.5", pi * 0.015 * R},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    const double cut = area_of(scene(c.geometry, dx, "", false, "boundary_volume = \"cut\""));
    const double full = static_cast<double>(count_of(scene(c.geometry, dx, ""))) * dx * dx;
    MESSAGE(fmt::format("{}: exact {:.6e} m^2, cut volumes {:.6e} ({:+.2e}), full cells {:.6e} ({:+.2e})", c.name, c.area, cut,
                        cut / c.area - 1, full, full / c.area - 1));
    CHECK(std::abs(cut / c.area - 1) < 1e-3);
    CHECK(std::abs(full / c.area - 1) < 0.01);
  }
}

// A step traction over the whole bottom edge of a 160 x 50 mm body (the rectangle, or a polygon
// whose sides lean in by 20 mm); the front's speed between two depths from the half-plateau
// arrival of the mean v_y of the points within 10 mm of x = 80 mm, stopped before any reflection
// or release from a side reaches them (as test_verification's plane-wave test). [m/s]
static double plane_wave_speed(const std::string& geometry) {
  const double dx = 1e-3, sigma = 1e6, E = 8e9, rho = 1000, c = std::sqrt(9 * E / (8 * rho));
  System sys(load(scene(geometry, dx, fmt::format("[[load]]\nkind = \"traction\"\nedge = \"bottom\"\ntraction = [0.0, {}]\n", sigma))));
  const Points& P = sys.points();
  const double depth[2] = {0.0105, 0.0355};
  std::vector<uint32_t> probe[2];
  for (size_t i = 0; i < P.n; ++i)
    for (int r = 0; r < 2; ++r)
      if (std::abs(P.y[i] - depth[r]) < 1e-9 && std::abs(P.x[i] - 0.080) < 0.010) probe[r].push_back(static_cast<uint32_t>(i));
  REQUIRE(probe[0].size() == 20);
  REQUIRE(probe[1].size() == 20);
  const double plateau = sigma / (rho * c);
  const double t_end = 1.3 * depth[1] / c;
  REQUIRE(t_end < 0.9 * std::min(2 * 0.050 - depth[1], 0.080 - 0.010 - 0.020 * depth[1] / 0.050) / c);
  const auto arrival = half_plateau_arrivals(sys, probe, plateau, t_end);
  REQUIRE(arrival[0] > 0);
  REQUIRE(arrival[1] > 0);
  return (depth[1] - depth[0]) / (arrival[1] - arrival[0]);
}

TEST_CASE("shapes: a plane wave crosses a polygon-bounded strip at the rectangle's speed (within 1%)") {
  const double rect = plane_wave_speed("length = 0.160\nwidth = 0.050");
  const double poly =
      plane_wave_speed("shape = \"polygon\"\nvertices = [[0.0, 0.0], [0.160, 0.0], [0.140, 0.050], [0.020, 0.050]]");
  MESSAGE(fmt::format("plane wave: rectangle {:.1f} m/s, polygon strip {:.1f} m/s ({:+.3f}%)", rect, poly, 100 * (poly / rect - 1)));
  CHECK(poly == doctest::Approx(rect).epsilon(0.01));
}

TEST_CASE("shapes: on a disk, a region traction's force is traction x arc length x thickness, and K + U = work within 1%") {
  // A disk of radius 10 mm (20 points per radius, cut volumes), pushed down on its upper arc
  // y >= yc + R/2 (the arc between 30 and 150 degrees, length 2 pi R / 3), held at its bottom.
  const double R = 0.010;
  const std::string text = scene(
      "shape = \"circle\"\ncenter = [0.010, 0.010]\nradius = 0.010", R / 20,
      "[[region]]\nname = \"cap\"\nbox = [[0.0, 0.015], [0.020, 0.021]]\n"
      "[[region]]\nname = \"foot\"\nshape = \"circle\"\ncenter = [0.010, 0.0]\nradius = 0.002\n"
      "[[load]]\nkind = \"traction\"\nregion = \"cap\"\ntraction = [0.0, -2.0e6]\nhistory = [[0.0, 0.0], [1.0e-6, 1.0]]\n"
      "[[load]]\nkind = \"fixed\"\nregion = \"foot\"\n[output]\nhistory_interval = 0.25e-6\n",
      false, "boundary_volume = \"cut\"");
  const ExperimentConfig cfg = load(text);
  {
    System S(cfg);
    double scale = 0;
    const std::vector<uint32_t> idx = region_boundary({S.points(), cfg, cfg.loads[0], "load[0]"}, scale);
    double vol = 0;
    for (uint32_t i : idx) {
      vol += S.points().vol[i];
      CHECK(S.points().y[i] > 0.015 - 1e-12);
    }
    const double arc = 2 * std::numbers::pi * R / 3;
    MESSAGE(fmt::format("cap: {} boundary points, force per unit traction {:.6e} m^2, arc x h {:.6e} m^2", idx.size(), vol * scale,
                        arc * 0.001));
    CHECK(vol * scale == doctest::Approx(arc * 0.001).epsilon(1e-3));
  }
  RunOptions opt;
  opt.quiet = true;
  const RunResult r = run_experiment(cfg, opt);
  REQUIRE(r.exit_code == kExitOk);
  const auto& cols = r.history_columns;
  const auto col = [&](const char* n) { return static_cast<size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin()); };
  const size_t K = col("kinetic_energy"), U = col("strain_energy"), W = col("external_work");
  const double end = r.history.back()[W];
  REQUIRE(end > 0);
  double worst = 0;
  for (const auto& row : r.history)
    if (row[W] > 0.05 * end) worst = std::max(worst, std::abs(row[K] + row[U] - row[W]) / row[W]);
  MESSAGE(fmt::format("disk: work {:.4e} J, worst |K + U - W| / W = {:.2e}", end, worst));
  CHECK(worst < 0.01);
}

TEST_CASE("shapes: regions pick no_fail points and materials (later wins, graded over the region's own box)") {
  const std::string text = scene(
      "length = 0.020\nwidth = 0.010", 0.5e-3,
      "[[region]]\nname = \"layer\"\nbox = [[0.0, 0.006], [0.020, 0.010]]\n"
      "[[region]]\nname = \"spot\"\nshape = \"circle\"\ncenter = [0.015, 0.008]\nradius = 0.0015\n"
      "[[material.region]]\nregion = \"layer\"\ngradient = \"linear\"\naxis = \"y\"\n"
      "from = { E = 4.0e9, rho = 1200.0, G0 = 30.0 }\nto = { E = 12.0e9, rho = 1800.0, G0 = 90.0 }\n"
      "[[material.region]]\nregion = \"spot\"\ngradient = \"homogeneous\"\nE = 20.0e9\nrho = 2000.0\nG0 = 10.0\n"
      "[[no_fail]]\nregion = \"spot\"\n",
      true);
  System S(load(text));
  const Points& P = S.points();
  size_t layer = 0, spot = 0, rest = 0;
  for (size_t i = 0; i < P.n; ++i) {
    const bool in_spot = std::hypot(P.x[i] - 0.015, P.y[i] - 0.008) <= 0.0015;
    const bool in_layer = P.y[i] >= 0.006;
    if (in_spot) {
      ++spot;
      CHECK(P.E[i] == 20.0e9);
      for (uint32_t k = S.bonds().offset[i]; k < S.bonds().offset[i + 1]; ++k) CHECK(S.bonds().breakable[k] == 0);
    } else if (in_layer) {
      ++layer;
      const double t = (P.y[i] - 0.006) / 0.004;  // linear law over the region's box
      CHECK(P.E[i] == doctest::Approx(4.0e9 + t * 8.0e9).epsilon(1e-12));
      CHECK(P.rho[i] == doctest::Approx(1200.0 + t * 600.0).epsilon(1e-12));
    } else {
      ++rest;
      CHECK(P.E[i] == 8.0e9);
    }
  }
  CHECK(spot > 20);
  CHECK(layer > 200);
  CHECK(rest > 200);
}

TEST_CASE("shapes: a body in two pieces runs, and pdlab check counts them; holes leave no points in them") {
  const std::string text = scene("shape = \"circle\"\ncenter = [0.005, 0.005]\nradius = 0.004\n"
                                 "[[geometry.add]]\nshape = \"circle\"\ncenter = [0.020, 0.005]\nradius = 0.004\n"
                                 "[[geometry.subtract]]\nshape = \"rectangle\"\nbox = [[0.004, 0.004], [0.006, 0.006]]",
                                 0.5e-3, "");
  Points P;
  build_lattice(load(text), P);
  CHECK(count_pieces(P) == 2);
  CHECK_FALSE(P.full_grid());
  for (size_t i = 0; i < P.n; ++i) CHECK_FALSE((std::abs(P.x[i] - 0.005) < 0.001 && std::abs(P.y[i] - 0.005) < 0.001));
  CHECK(P.x0 == doctest::Approx(0.001));
  TempDir dir("shapes", "pieces");
  write_text(dir / "p.toml", text);
  CHECK(shell(fmt::format("{} check {} > {} 2>&1", PDLAB_EXE, quote(dir / "p.toml"), quote(dir / "out.txt"))) == 0);
  CHECK(contains(read_text(dir / "out.txt"), "2 pieces"));
}

TEST_CASE("shapes: bad shapes and regions are refused with one line naming the key (exit 2, nothing written)") {
  const std::string rect = "length = 0.020\nwidth = 0.010";
  struct Case {
    const char* name;
    std::string text;
    bool build;
    std::string key, part;
  };
  const std::vector<Case> cases = {
      {"self-intersecting polygon", scene("shape = \"polygon\"\nvertices = [[0.0, 0.0], [0.01, 0.01], [0.01, 0.0], [0.0, 0.01]]", 1e-3, ""),
       false, "geometry.vertices", "simple polygon"},
      {"two vertices", scene("shape = \"polygon\"\nvertices = [[0.0, 0.0], [0.01, 0.01]]", 1e-3, ""), false,
       "geometry.vertices", "at least three"},
      {"too many vertices", scene(fmt::format("shape = \"polygon\"\nvertices = [{}]", [] {
                                    std::string v;
                                    for (int k = 0; k < 2100; ++k)
                                      v += fmt::format("{}[{}, {}]", k ? ", " : "", std::cos(k * 0.003), std::sin(k * 0.003));
                                    return v;
                                  }()), 0.05, ""),
       false, "geometry.vertices", "at most 2000"},
      {"subtraction removes everything", scene(rect + "\n[[geometry.subtract]]\nbox = [[-0.001, -0.001], [0.021, 0.011]]", 1e-3, ""),
       true, "geometry", "no lattice point"},
      {"undefined region", scene(rect, 1e-3, "[[load]]\nkind = \"fixed\"\nregion = \"base\"\n"), false, "load[0].region",
       "no [[region]] is named \"base\""},
      {"two regions with one name",
       scene(rect, 1e-3, "[[region]]\nname = \"a\"\nbox = [[0, 0], [0.01, 0.01]]\n[[region]]\nname = \"a\"\nbox = [[0, 0], [0.01, 0.01]]\n"),
       false, "region[1].name", "defined already"},
      {"load region selecting no point",
       scene(rect, 1e-3, "[[region]]\nname = \"out\"\nshape = \"circle\"\ncenter = [0.05, 0.05]\nradius = 0.001\n"
                         "[[load]]\nkind = \"velocity\"\nregion = \"out\"\nvelocity = [1.0, 0.0]\n"),
       true, "load[0].region", "selects no points"},
      {"region and box together",
       scene(rect, 1e-3, "[[region]]\nname = \"a\"\nbox = [[0, 0], [0.01, 0.01]]\n[[load]]\nkind = \"fixed\"\nregion = \"a\"\n"
                         "box = [[0, 0], [0.01, 0.01]]\n"),
       false, "load[0].box", "conflicts with region"},
      {"annulus radii", scene("shape = \"annulus\"\ncenter = [0, 0]\ninner_radius = 0.01\nouter_radius = 0.005", 1e-3, ""), false,
       "geometry.inner_radius", "inner_radius < outer_radius"},
      {"box without box", scene(rect + "\n[[geometry.add]]\nlength = 0.01\nwidth = 0.01", 1e-3, ""), false,
       "geometry.add[0].box", "box = [[x0, y0], [x1, y1]]"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    const InputError e = error_of(c.text, c.build);
    const std::string w = e.what();
    CAPTURE(w);
    CHECK(e.key() == c.key);
    CHECK(e.file() == "t.toml");
    CHECK(w.find('\n') == std::string::npos);
    CHECK(contains(w, c.part));
  }
  // From the command line: exit 2, one line, no output folder.
  TempDir dir("shapes", "bad");
  write_text(dir / "bad.toml", cases[3].text);
  const int rc = shell(fmt::format("cd {} && {} run bad.toml -q > out.txt 2> err.txt", quote(dir.path), PDLAB_EXE));
  CHECK(rc == 2);
  CHECK(lines(read_text(dir / "err.txt")).size() == 1);
  CHECK_FALSE(fs::exists(dir / "out" / "shape"));
}
