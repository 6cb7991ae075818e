// Bodies from meshes and point files run through the experiment file ([geometry] shape = "mesh" or
// "points"): a mesh of squares against the lattice rectangle it reproduces, a plane wave on a
// triangle mesh against the lattice's arrival, a point file written from a mesh's points against
// the mesh run, and the bad input a user can give (one line, exit 2, nothing written).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"
#include "plane_pulse.hpp"
#include "test_util.hpp"

using namespace pdlab;
using pdlab::test::contains;
namespace fs = std::filesystem;

namespace {

const std::string kMesh = std::string(PDLAB_TEST_DATA) + "/mesh/";

// The material, model and time tables the runs share (E, rho: c = sqrt(E / rho) = 2828 m/s).
std::string common_tables(bool fracture, double end) {
  return fmt::format(
      "[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\nG0 = 100.0\n"
      "[model]\nmicromodulus = \"conical\"\nfracture = {}\n[time]\nend = {}\ndt = 2.0e-8\n",
      fracture ? "true" : "false", end);
}

std::string mesh_geometry(const std::string& file) {
  return fmt::format("[geometry]\nshape = \"mesh\"\nfile = \"{}\"\nthickness = 0.001\n[discretization]\nm = 3\n", file);
}

RunResult run_quiet(const ExperimentConfig& cfg, const fs::path& out) {
  RunOptions opt;
  opt.out_dir = out.string();
  opt.quiet = true;
  opt.plots = false;
  opt.keep_results = true;
  return run_experiment(cfg, opt);
}

// Every number of two summaries, key by key (the run's own timings, names and rates left out):
// the largest relative difference goes to `worst`, with `where` the key it was found at.
void largest_difference(const nlohmann::json& a, const nlohmann::json& b, double& worst, std::string& where,
                        const std::string& at = "") {
  static const std::vector<std::string> skip = {"wall_time_s", "model_time_s", "setup_time_s", "halo_time_s",
                                                "bond_updates_per_s", "experiment", "source_file", "threads", "grid"};
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it)
      if (std::find(skip.begin(), skip.end(), it.key()) == skip.end() && b.contains(it.key()))
        largest_difference(it.value(), b[it.key()], worst, where, at + "." + it.key());
  } else if (a.is_array() && b.is_array() && a.size() == b.size()) {
    for (size_t k = 0; k < a.size(); ++k) largest_difference(a[k], b[k], worst, where, at + fmt::format("[{}]", k));
  } else if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    const double d = x == y ? 0.0 : std::abs(x - y) / std::max(std::abs(x), std::abs(y));
    if (d > worst) worst = d, where = at;
  }
}
double largest_difference(const nlohmann::json& a, const nlohmann::json& b, std::string& where) {
  double worst = 0;
  largest_difference(a, b, worst, where);
  return worst;
}

// The one-line message the experiment text's InputError gives; fails if it throws none.
std::string load_error(const std::string& text) {
  try {
    load_experiment_text(text, (fs::temp_directory_path() / "mesh_body.toml").string());
  } catch (const InputError& e) {
    const std::string m = e.what();
    CHECK_MESSAGE(m.find('\n') == std::string::npos, m);
    return m;
  }
  FAIL("no InputError");
  return {};
}

}  // namespace

TEST_CASE("mesh bodies: a mesh of squares of a rectangle gives the lattice rectangle's summary within 1e-9 relative") {
  if (!mesh_reader_available()) return;
  register_builtin_plugins();
  test::TempDir tmp("mesh_body", "squares");
  // The lattice rectangle of rectangle_quads.geo (20 x 10 mm, 1 mm squares), a pre-crack from the
  // left edge, a traction on the top edge (the mesh's curve "top"), a probe at the bottom. The
  // crack's tip lies off the lattice's lines: a bond through the tip itself is cut or not by the
  // round-off of its ends' coordinates, which the mesh's centroids carry (1e-16 m).
  const std::string rest = common_tables(true, 4.0e-6) +
                           "[[crack]]\nfrom = [0.0, 0.005]\nto = [0.0062, 0.005]\n"
                           "[[probe]]\nname = \"bottom\"\npoint = [0.010, 0.0]\nthreshold = 1.0e-4\n";
  const std::string load = "kind = \"traction\"\ntraction = [0.0, -2.0e6]\n";
  const RunResult grid = run_quiet(load_experiment_text("[experiment]\nname = \"grid\"\n[geometry]\nlength = 0.020\nwidth = 0.010\n"
                                                        "thickness = 0.001\n[discretization]\ndx = 0.001\nm = 3\n" +
                                                            rest + "[[load]]\nedge = \"top\"\n" + load,
                                                        "grid.toml"),
                                   tmp / "grid");
  const RunResult mesh = run_quiet(
      load_experiment_text("[experiment]\nname = \"mesh\"\n" + mesh_geometry(kMesh + "rectangle_quads.geo") + rest +
                               "[[load]]\nregion = \"top\"\n" + load,
                           "mesh.toml"),
      tmp / "mesh");
  REQUIRE(grid.exit_code == kExitOk);
  REQUIRE(mesh.exit_code == kExitOk);
  CHECK(mesh.summary["points"] == grid.summary["points"]);
  CHECK(mesh.summary["directed_bonds"] == grid.summary["directed_bonds"]);
  CHECK(grid.summary["probes"]["bottom"]["arrival_time"].is_number());  // the comparison covers a wave that arrived
  std::string where;
  const double d = largest_difference(grid.summary, mesh.summary, where);
  MESSAGE(fmt::format("largest relative difference {:.3e} at {}", d, where));
  CHECK(d <= 1e-9);
}

TEST_CASE("mesh bodies: a plane wave on a triangle mesh arrives within 2% of the lattice rectangle's time") {
  if (!mesh_reader_available()) return;
  register_builtin_plugins();
  // An 80 x 40 mm plate, a step traction over the bottom edge; arrival = the mean v_y of the points
  // within 10 mm of the middle of a row at depth y first reaching half the plateau
  // sigma / (rho c) (test/plane_pulse.hpp). The rows at 8.5 and 18.5 mm are reached by the side
  // edges' release only after 30 mm of travel and by the top's reflection after 62 mm, both later
  // than the run's end at 1.3 x 18 mm of travel. Reference: the lattice plate of dx = 1 mm, m = 3.
  const double sigma = 1.0e6, E = 8.0e9, rho = 1000.0, c = std::sqrt(9 * E / (8 * rho));  // plane stress, nu = 1/3
  const double plateau = sigma / (rho * c), depth[2] = {0.0085, 0.0185};
  const std::string load = fmt::format("kind = \"traction\"\ntraction = [0.0, {}]\n", sigma);
  const auto arrivals = [&](const ExperimentConfig& cfg) {
    System sys(cfg);
    const Points& P = sys.points();
    std::vector<uint32_t> probe[2];
    for (int r = 0; r < 2; ++r)
      for (size_t i = 0; i < P.n; ++i)
        if (std::abs(P.x[i] - 0.040) <= 0.010 && std::abs(P.y[i] - depth[r]) <= 0.5 * P.spacing(i)) probe[r].push_back(static_cast<uint32_t>(i));
    REQUIRE(probe[0].size() >= 10);
    REQUIRE(probe[1].size() >= 10);
    return test::half_plateau_arrivals(sys, probe, plateau, 1.3 * depth[1] / c);
  };
  const auto grid = arrivals(load_experiment_text("[experiment]\nname = \"grid\"\n[geometry]\nlength = 0.080\nwidth = 0.040\n"
                                                  "thickness = 0.001\n[discretization]\ndx = 0.001\nm = 3\n" +
                                                      common_tables(false, 1.0e-6) + "[[load]]\nedge = \"bottom\"\n" + load,
                                                  "grid.toml"));
  const auto mesh = arrivals(load_experiment_text("[experiment]\nname = \"mesh\"\n" + mesh_geometry(kMesh + "plate_triangles.geo") +
                                                      common_tables(false, 1.0e-6) + "[[load]]\nregion = \"bottom\"\n" + load,
                                                  "mesh.toml"));
  for (int r = 0; r < 2; ++r) {
    MESSAGE(fmt::format("depth {} mm: lattice {:.4f} us, mesh {:.4f} us ({:+.2f}%)", depth[r] * 1e3, grid[r] * 1e6, mesh[r] * 1e6,
                        100 * (mesh[r] / grid[r] - 1)));
    REQUIRE(grid[r] > 0);
    REQUIRE(mesh[r] > 0);
    CHECK(std::abs(mesh[r] / grid[r] - 1) <= 0.02);
  }
}

TEST_CASE("point files: a point file written from a mesh's points reproduces the mesh run bit for bit") {
  if (!mesh_reader_available()) return;
  register_builtin_plugins();
  test::TempDir tmp("mesh_body", "points");
  // A cracking run: a pre-crack from the left edge, the top 2 mm pulled up and the bottom 2 mm held,
  // selected by boxes, which select the same points of either body.
  const std::string rest = common_tables(true, 6.0e-6) +
                           "[[crack]]\nfrom = [0.0, 0.020]\nto = [0.030, 0.020]\n"
                           "[[load]]\nkind = \"velocity\"\nbox = [[0.0, 0.038], [0.080, 0.040]]\nvelocity = [0.0, 20.0]\n"
                           "[[load]]\nkind = \"fixed\"\nbox = [[0.0, 0.0], [0.080, 0.002]]\n"
                           "[output]\nsnapshots = [6.0e-6]\nfields = [\"damage\", \"displacement\"]\n";
  const ExperimentConfig mesh_cfg =
      load_experiment_text("[experiment]\nname = \"mesh\"\n" + mesh_geometry(kMesh + "plate_triangles.geo") + rest, "mesh.toml");
  // The points as the run holds them, written in hex floats (exact) and in the reverse order:
  // the body's own order comes from the coordinates alone.
  const PointCloud& c = *mesh_cfg.geometry.cloud;
  const fs::path csv = tmp / "points.csv";
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    REQUIRE(f != nullptr);
    std::fprintf(f, "# the points of plate_triangles.geo\nx,y,area\n");
    for (size_t k = c.size(); k-- > 0;) std::fprintf(f, "%a,%a,%a\n", c.x[k], c.y[k], c.area[k]);
    std::fclose(f);
  }
  const ExperimentConfig point_cfg = load_experiment_text(
      fmt::format("[experiment]\nname = \"points\"\n[geometry]\nshape = \"points\"\nfile = \"{}\"\nthickness = 0.001\n"
                  "[discretization]\nm = 3\n",
                  csv.string()) +
          rest,
      "points.toml");
  const RunResult mesh = run_quiet(mesh_cfg, tmp / "mesh");
  const RunResult points = run_quiet(point_cfg, tmp / "points");
  REQUIRE(mesh.exit_code == kExitOk);
  REQUIRE(points.exit_code == kExitOk);
  REQUIRE(mesh.summary["broken_bonds"].get<size_t>() > 0);  // the comparison covers bonds that broke
  std::string where;
  CHECK_MESSAGE(largest_difference(mesh.summary, points.summary, where) == 0.0, where);
  CHECK(mesh.coordinates == points.coordinates);
  REQUIRE(mesh.snapshots.size() == points.snapshots.size());
  for (size_t s = 0; s < mesh.snapshots.size(); ++s) CHECK(mesh.snapshots[s].fields == points.snapshots[s].fields);
  CHECK(mesh.history == points.history);
}

TEST_CASE("mesh bodies: bad input gives one line naming the experiment file, the key and what was expected") {
  register_builtin_plugins();
  test::TempDir tmp("mesh_body", "bad");
  const std::string rest = common_tables(false, 1.0e-6);
  const auto with = [&](const std::string& shape, const std::string& file, const std::string& extra = "") {
    return fmt::format("[experiment]\nname = \"bad\"\n[geometry]\nshape = \"{}\"\nfile = \"{}\"\n[discretization]\nm = 3\n", shape, file) +
           rest + extra;
  };
  const auto write = [&](const std::string& name, const std::string& text) {
    test::write_text(tmp / name, text);
    return (tmp / name).string();
  };
  CHECK(contains(load_error(with("mesh", (tmp / "missing.geo").string())), "key 'geometry.file'"));
  CHECK(contains(load_error(with("mesh", (tmp / "missing.geo").string())), "no such file"));
  const std::string no_area = write("no_area.csv", "x,y\n0,0\n");
  CHECK(contains(load_error(with("points", no_area)), "no 'area' column"));
  const std::string negative = write("negative.csv", "x,y,area\n0,0,1e-6\n0.001,0,-1e-6\n");
  CHECK(contains(load_error(with("points", negative)), "expected a positive finite area"));
  const std::string nan = write("nan.csv", "x,y,area\n0,0,1e-6\n0.001,0,nan\n");
  CHECK(contains(load_error(with("points", nan)), "expected a positive finite area"));
  const std::string twice = write("twice.csv", "x,y,area\n0,0,1e-6\n0,0,1e-6\n");
  CHECK(contains(load_error(with("points", twice)), "expected distinct points"));
  std::string rows = "x,y,area,region\n";  // 10 x 10 points of 1 mm, regions left and right
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i) rows += fmt::format("{},{},1e-6,{}\n", 0.0005 + 0.001 * i, 0.0005 + 0.001 * j, i < 5 ? "left" : "right");
  const std::string good = write("good.csv", rows);
  // A region the file does not have; a spacing given for points that carry their own.
  CHECK(contains(load_error(with("points", good, "[[load]]\nkind = \"fixed\"\nregion = \"middle\"\n")),
                 "no [[region]] or set of"));
  CHECK(contains(load_error(with("points", good, "[[load]]\nkind = \"fixed\"\nregion = \"middle\"\n")), "defined: left, right"));
  CHECK(contains(load_error(fmt::format("[experiment]\nname = \"bad\"\n[geometry]\nshape = \"points\"\nfile = \"{}\"\n"
                                        "[discretization]\ndx = 0.001\nm = 3\n",
                                        good) +
                            rest),
                 "expected no dx with shape = \"points\""));
  CHECK(contains(load_error(with("points", kMesh + "rectangle_quads.geo")), "expected a point file"));
  if (mesh_reader_available()) {
    CHECK(contains(load_error(with("mesh", kMesh + "curves_only.geo")), "the mesh has no 2D elements"));
    CHECK(contains(load_error(with("mesh", kMesh + "unmeshable.geo")), "gmsh: The 1D mesh seems not to be forming a closed loop"));
    // A traction names a surface: refused where the body is set up, before anything is written.
    const ExperimentConfig surface = load_experiment_text(
        with("mesh", kMesh + "rectangle_quads.geo", "[[load]]\nkind = \"traction\"\nregion = \"body\"\ntraction = [0.0, 1.0]\n"),
        "surface.toml");
    try {
      System S(surface);
      FAIL("no InputError");
    } catch (const InputError& e) {
      CHECK(contains(e.what(), "expected a physical curve"));
    }
  }
  // Through the CLI: exit 2, one line on stderr, and no output folder.
  const std::string bad = write("bad_run.toml", with("points", no_area));
  const fs::path out = tmp / "out";
  const std::string cmd = fmt::format("'{}' run '{}' --out '{}' > '{}' 2>&1", PDLAB_EXE, bad, out.string(), (tmp / "log").string());
  const int status = std::system(cmd.c_str());
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == kExitInput);
  CHECK(test::lines(test::read_text(tmp / "log")).size() == 1);
  CHECK(!fs::exists(out));
}
