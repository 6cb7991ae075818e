// Points not on one lattice (point_source.hpp, cloud_neighbors.hpp): a structured quad mesh of a
// rectangle is the lattice rectangle (points, areas, families, partial volumes, edge sets); the
// element areas of meshed curved bodies (a disk, the compact-tension specimen, the notched
// Brazilian disk) equal the exact area less the circular segments the mesh's chords cut off;
// point files read back exactly; the Hilbert order is a permutation independent of the input
// order; bad input gives one line naming the file. The Gmsh parts run only in a build with Gmsh.
#include <doctest/doctest.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include <fmt/core.h>

#include "pdlab/cloud_neighbors.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/system.hpp"
#include "test_util.hpp"

#ifdef PDLAB_HAVE_GMSH
#include <gmsh.h>
#endif

using namespace pdlab;
using namespace pdlab::test;

namespace {

const std::string kData = std::string(PDLAB_TEST_DATA) + "/mesh/";
const std::string kExperiments = std::string(PDLAB_SOURCE_DIR) + "/experiments/";

// The lattice rectangle of the mesh rectangle_quads.geo: 20 x 10 mm, dx = 1 mm, m = 3, full grid.
ExperimentConfig rectangle_config() {
  register_builtin_plugins();
  return load_experiment_text(
      "[experiment]\nname = \"grid\"\n[geometry]\nlength = 0.020\nwidth = 0.010\nthickness = 0.001\n"
      "[discretization]\ndx = 0.001\nm = 3\n[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\n"
      "G0 = 50.0\n[model]\nfracture = false\n[time]\nend = 1.0e-6\nsafety = 0.5\n",
      "grid.toml");
}

// The one-line message of the InputError `f` throws; fails if it throws none.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    const std::string m = e.what();
    CHECK_MESSAGE(m.find('\n') == std::string::npos, m);
    return m;
  }
  FAIL("no InputError");
  return {};
}

PointCloud rectangle_points(const System& S) {
  PointCloud c;
  c.x = S.points().x, c.y = S.points().y;
  for (size_t i = 0; i < S.n(); ++i) c.area.push_back(S.points().vol[i] / S.points().thickness);
  return c;
}

std::string csv_of(const PointCloud& c, const char* fmt_spec) {
  std::string text = "# written by test_point_source\nx, y, area, region\n";
  const std::string f = std::string("{") + fmt_spec + "}";
  for (size_t i = 0; i < c.size(); ++i)
    text += fmt::format(fmt::runtime(f + ", " + f + "," + f + ",{}\n"), c.x[i], c.y[i], c.area[i], i % 3 == 0 ? "top" : "rest");
  return text;
}

#ifdef PDLAB_HAVE_GMSH
// The chords of the line elements of the physical curves `names` of `path` (meshed in 2D), and
// the area between them and a circle of radius r about (cx, cy): sum over chords of r^2 (t - sin t) / 2,
// t the angle a chord subtends. Read through Gmsh itself, independently of read_mesh.
struct Chords {
  double segments = 0;
  size_t count = 0;
};
Chords chords(const std::string& path, const std::vector<std::string>& names, double cx, double cy, double r) {
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::open(path);
  gmsh::model::mesh::generate(2);
  Chords sum;
  gmsh::vectorpair groups;
  gmsh::model::getPhysicalGroups(groups, 1);
  for (const auto& [dim, tag] : groups) {
    std::string name;
    gmsh::model::getPhysicalName(dim, tag, name);
    if (std::find(names.begin(), names.end(), name) == names.end()) continue;
    std::vector<int> curves;
    gmsh::model::getEntitiesForPhysicalGroup(dim, tag, curves);
    for (int curve : curves) {
      std::vector<int> types;
      std::vector<std::vector<size_t>> tags, nodes;
      gmsh::model::mesh::getElements(types, tags, nodes, 1, curve);
      for (size_t k = 0; k + 1 < nodes.at(0).size(); k += 2) {
        std::vector<double> a, b, pa, pb;
        gmsh::model::mesh::getNode(nodes[0][k], a, pa);
        gmsh::model::mesh::getNode(nodes[0][k + 1], b, pb);
        const double t = std::abs(std::atan2((a[0] - cx) * (b[1] - cy) - (a[1] - cy) * (b[0] - cx),
                                             (a[0] - cx) * (b[0] - cx) + (a[1] - cy) * (b[1] - cy)));
        sum.segments += r * r * (t - std::sin(t)) / 2;
        ++sum.count;
      }
    }
  }
  gmsh::finalize();
  return sum;
}

// The largest distance of a node of `path` (meshed in 2D) from the lattice of spacing dx: Gmsh
// places a structured mesh's nodes by transfinite interpolation, a few 1e-15 m off i dx.
double node_offset(const std::string& path, double dx) {
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::open(path);
  if (path.ends_with(".geo")) gmsh::model::mesh::generate(2);
  std::vector<size_t> tags;
  std::vector<double> xyz, param;
  gmsh::model::mesh::getNodes(tags, xyz, param, -1, -1, false, false);
  gmsh::finalize();
  double worst = 0;
  for (double v : xyz) worst = std::max(worst, std::abs(v - std::round(v / dx) * dx));
  return worst;
}

double total_area(const PointCloud& c) {
  double a = 0;
  for (double v : c.area) a += v;
  return a;
}
#endif

}  // namespace

TEST_CASE("point files: a rectangle's points written as CSV (%.17g and hex floats) and HDF5 read back exactly") {
  const System S(rectangle_config());
  const PointCloud c = rectangle_points(S);
  TempDir dir("point_source", "roundtrip");
  for (const char* spec : {":.17g", ":a"}) {
    write_text(dir / "p.csv", csv_of(c, spec));
    const PointCloud r = read_points((dir / "p.csv").string());
    REQUIRE(r.size() == c.size());
    CHECK(r.x == c.x);
    CHECK(r.y == c.y);
    CHECK(r.area == c.area);
    REQUIRE(r.region_names == std::vector<std::string>{"top", "rest"});
    for (size_t i = 0; i < r.size(); ++i) CHECK(r.region[i] == (i % 3 == 0 ? 0 : 1));
  }
  // HDF5: datasets x, y, area (doubles), region (integers), rho.
  const std::string h5 = (dir / "p.h5").string();
  {
    const hid_t f = H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t n = c.size();
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    std::vector<int32_t> region(c.size());
    std::vector<double> rho(c.size());
    for (size_t i = 0; i < c.size(); ++i) region[i] = static_cast<int32_t>(i % 2), rho[i] = 1000 + static_cast<double>(i);
    const std::pair<const char*, const std::vector<double>*> cols[] = {{"x", &c.x}, {"y", &c.y}, {"area", &c.area}, {"rho", &rho}};
    for (const auto& [name, v] : cols) {
      const hid_t d = H5Dcreate2(f, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v->data());
      H5Dclose(d);
    }
    const hid_t d = H5Dcreate2(f, "region", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, region.data());
    H5Dclose(d);
    H5Sclose(space);
    H5Fclose(f);
    const PointCloud r = read_points(h5);
    CHECK(r.x == c.x);
    CHECK(r.y == c.y);
    CHECK(r.area == c.area);
    CHECK(r.rho == rho);
    CHECK(r.region == region);
    CHECK(r.region_names == std::vector<std::string>{"0", "1"});
    CHECK(r.E.empty());
  }
}

TEST_CASE("point families: on a lattice the cloud's families and partial volumes are the lattice code's") {
  const System S(rectangle_config());
  const PointCloud c = rectangle_points(S);
  const BondFamily B = cloud_bond_family(c, S.horizon(), S.points().thickness, S.config().discretization.partial_volume);
  REQUIRE(B.offset == S.bonds().offset);
  REQUIRE(B.nbr == S.bonds().nbr);
  CHECK(B.twin == S.bonds().twin);
  for (size_t k = 0; k < B.size(); ++k) {
    CHECK(B.len[k] == S.bonds().len[k]);
    CHECK(std::abs(B.beta[k] - S.bonds().beta[k]) <= 1e-12);
    CHECK(std::abs(B.wv[k] - S.bonds().wv[k]) <= 1e-12 * S.bonds().wv[k]);
  }
  // Some bonds are partial (the ramp is exercised), and every bond has its twin.
  CHECK(std::count_if(B.beta.begin(), B.beta.end(), [](double b) { return b < 1; }) > 0);
  CHECK(std::find(B.twin.begin(), B.twin.end(), BondFamily::kNoTwin) == B.twin.end());
  // Unequal cells: beta_ij = beta_ji, and j in i's row exactly when i is in j's.
  PointCloud u = c;
  for (size_t i = 0; i < u.size(); ++i) u.area[i] *= 1 + 0.5 * static_cast<double>(i % 7) / 7;
  const BondFamily U = cloud_bond_family(u, S.horizon(), 1.0, true);
  for (size_t i = 0; i < u.size(); ++i)
    for (uint32_t k = U.offset[i]; k < U.offset[i + 1]; ++k) {
      REQUIRE(U.twin[k] != BondFamily::kNoTwin);
      CHECK(U.nbr[U.twin[k]] == i);
      CHECK(U.beta[U.twin[k]] == U.beta[k]);
    }
  // The bucket grid finds what the brute-force search finds.
  const Families F = cloud_families(u, S.horizon(), true);
  for (size_t i = 0; i < u.size(); i += 13) {
    std::vector<uint32_t> brute;
    for (size_t j = 0; j < u.size(); ++j)
      if (j != i && cloud_partial_volume(std::hypot(u.x[j] - u.x[i], u.y[j] - u.y[i]), S.horizon(), std::sqrt(u.area[i]),
                                         std::sqrt(u.area[j]), true) > 0)
        brute.push_back(static_cast<uint32_t>(j));
    CHECK(std::vector<uint32_t>(F.nbr.begin() + F.offset[i], F.nbr.begin() + F.offset[i + 1]) == brute);
  }
}

TEST_CASE("point order: the Hilbert curve visits neighbouring cells; the order is a permutation independent of the input order") {
  // On a 16 x 16 grid the curve is a path through all 256 cells, one step at a time.
  std::vector<std::pair<uint64_t, std::pair<int, int>>> cells;
  for (int x = 0; x < 16; ++x)
    for (int y = 0; y < 16; ++y) cells.push_back({hilbert_index(x, y, 4), {x, y}});
  std::sort(cells.begin(), cells.end());
  for (size_t k = 0; k < cells.size(); ++k) {
    CHECK(cells[k].first == k);
    if (k) CHECK(std::abs(cells[k].second.first - cells[k - 1].second.first) + std::abs(cells[k].second.second - cells[k - 1].second.second) == 1);
  }
  const System S(rectangle_config());
  PointCloud c = rectangle_points(S);
  c.region.assign(c.size(), 0), c.region_names = {"body"};
  c.sets.push_back({"first_row", 1, {0, 1, 2, 3}});
  const std::vector<uint32_t> order = hilbert_order(c.x, c.y);
  std::vector<uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (size_t k = 0; k < sorted.size(); ++k) REQUIRE(sorted[k] == k);
  const PointCloud h = permuted(c, order);
  std::vector<uint32_t> shuffle(c.size());
  std::iota(shuffle.begin(), shuffle.end(), 0u);
  std::shuffle(shuffle.begin(), shuffle.end(), std::mt19937(12345));
  const PointCloud s = permuted(c, shuffle);
  const PointCloud hs = permuted(s, hilbert_order(s.x, s.y));
  CHECK(hs.x == h.x);
  CHECK(hs.y == h.y);
  CHECK(hs.sets.at(0).points == h.sets.at(0).points);
  for (uint32_t i : h.sets[0].points) CHECK(h.y[i] == c.y[0]);
  // Locality: the mean step between consecutive points. Row by row it is (180 dx + 19 rows'
  // returns of about 19 dx) / 199 = 1.81 dx; along the curve fewer long jumps remain.
  double steps = 0;
  for (size_t k = 1; k < h.size(); ++k) steps += std::hypot(h.x[k] - h.x[k - 1], h.y[k] - h.y[k - 1]);
  MESSAGE(fmt::format("mean step along the Hilbert order: {:.3f} dx", steps / static_cast<double>(h.size() - 1) / S.points().dx));
  CHECK(steps / static_cast<double>(h.size() - 1) < 1.5 * S.points().dx);
}

TEST_CASE("point files: bad input gives one line naming the file and what was expected") {
  TempDir dir("point_source", "bad");
  const auto bad = [&](const std::string& name, const std::string& text) {
    write_text(dir / name, text);
    return error_of([&] { read_points((dir / name).string()); });
  };
  const std::string missing = (dir / "none.csv").string();
  CHECK(contains(error_of([&] { read_points(missing); }), missing + ": no such file"));
  CHECK(contains(error_of([&] { read_mesh((dir / "none.msh").string()); }), "none.msh: no such file"));
  CHECK(contains(bad("cols.csv", "x,y\n0,0\n"), "cols.csv:1: the header names no 'area' column"));
  CHECK(contains(bad("typo.csv", "x,y,aera\n0,0,1\n"), "did you mean 'area'?"));
  CHECK(contains(bad("neg.csv", "x,y,area\n0,0,1e-6\n0.001,0,-1e-6\n"), "neg.csv:3: point 1: expected a positive finite area [m^2], got -1e-06"));
  CHECK(contains(bad("zero.csv", "x,y,area\n0,0,0\n"), "zero.csv:2: point 0: expected a positive finite area"));
  CHECK(contains(bad("nan.csv", "x,y,area\n0,0,nan\n"), "nan.csv:2: point 0: expected a positive finite area [m^2], got nan"));
  CHECK(contains(bad("dup.csv", "x,y,area\n0,0,1\n# a comment\n1,0,1\n0,0,1\n"),
                 "dup.csv:5: point 0 (line 2) and point 2 (line 5) are both at (0, 0) m (expected distinct points)"));
  CHECK(contains(bad("text.csv", "x,y,area\n0,0,1\n1,zero,1\n"), "text.csv:3: column 'y': expected a number, got 'zero'"));
  CHECK(contains(bad("short.csv", "x,y,area\n0,0\n"), "short.csv:2: expected 3 comma-separated values"));
  CHECK(contains(bad("E.csv", "x,y,area,E\n0,0,1,-5\n"), "E.csv:2: point 0: expected a positive finite E"));
  CHECK(contains(bad("empty.csv", "# nothing\n"), "empty.csv: no header line"));
  CHECK(contains(bad("plain.txt", "x,y,area\n"), "expected a point file, .csv, .h5 or .hdf5"));
  CHECK(contains(bad("fake.h5", "x,y,area\n"), "fake.h5: not an HDF5 file"));
}

#ifdef PDLAB_HAVE_GMSH

TEST_CASE("meshes: a structured quad mesh of a rectangle gives the lattice's points, areas, families and edge sets") {
  REQUIRE(mesh_reader_available());
  const System S(rectangle_config());
  const PointCloud m = read_mesh(kData + "rectangle_quads.geo");
  REQUIRE(m.size() == S.n());
  const double dx = S.points().dx;
  // Tolerances from the nodes' offsets delta off the lattice: a centroid moves by at most delta,
  // an area by at most 4 dx delta, to first order; 1e-14 more for the arithmetic's rounding.
  const double delta = node_offset(kData + "rectangle_quads.geo", dx);
  MESSAGE(fmt::format("rectangle mesh: nodes at most {:.2e} m ({:.2e} dx) off the lattice", delta, delta / dx));
  CHECK(delta < 1e-11 * dx);
  const double tol_x = delta + 1e-14 * 0.020, tol_a = 4 * dx * delta + 1e-14 * dx * dx;
  // The lattice point of each element: its cell (the centroid rounded to the lattice).
  std::vector<uint32_t> order(m.size());
  std::set<size_t> seen;
  for (size_t k = 0; k < m.size(); ++k) {
    const long i = std::lround(m.x[k] / dx - 0.5), j = std::lround(m.y[k] / dx - 0.5);
    const size_t l = S.points().index(static_cast<int>(i), static_cast<int>(j));
    REQUIRE(l < S.n());
    seen.insert(l);
    order[l] = static_cast<uint32_t>(k);
    CHECK(std::abs(m.x[k] - S.points().x[l]) <= 1e-12 * 0.020);  // the required 1e-12 relative
    CHECK(std::abs(m.y[k] - S.points().y[l]) <= 1e-12 * 0.020);
    CHECK(std::abs(m.x[k] - S.points().x[l]) <= tol_x);
    CHECK(std::abs(m.y[k] - S.points().y[l]) <= tol_x);
    CHECK(std::abs(m.area[k] - dx * dx) <= tol_a);
  }
  REQUIRE(seen.size() == S.n());
  const PointCloud p = permuted(m, order);  // in the lattice's row order
  const BondFamily B = cloud_bond_family(p, S.horizon(), S.points().thickness, true);
  REQUIRE(B.nbr == S.bonds().nbr);
  for (size_t k = 0; k < B.size(); ++k) {
    CHECK(std::abs(B.beta[k] - S.bonds().beta[k]) <= 1e-12);
    CHECK(std::abs(B.wv[k] - S.bonds().wv[k]) <= tol_a / (dx * dx) * S.bonds().wv[k]);
  }
  // Regions and sets: the body, and each edge's curve holds that edge's row or column of cells.
  CHECK(p.region_names == std::vector<std::string>{"body"});
  REQUIRE(p.set("body"));
  CHECK(p.set("body")->points.size() == S.n());
  const std::map<std::string, std::pair<int, size_t>> edges = {{"bottom", {1, 20}}, {"top", {1, 20}}, {"left", {0, 10}}, {"right", {0, 10}}};
  for (const auto& [name, want] : edges) {
    const PointSet* set = p.set(name);
    REQUIRE(set);
    CHECK(set->dim == 1);
    CHECK(set->points.size() == want.second);
    const double edge = name == "bottom" || name == "left" ? dx / 2 : (name == "top" ? 0.010 : 0.020) - dx / 2;
    for (uint32_t i : set->points) CHECK(std::abs((want.first ? p.y[i] : p.x[i]) - edge) <= tol_x);
  }
  const SpacingSummary s = summarize(m);
  CHECK(std::abs(s.mean_size - dx) <= 1e-14 * dx);  // the total area is exact: the nodes' offsets cancel
  CHECK(std::abs(s.min_size - dx) <= tol_a / dx);
  CHECK(std::abs(s.max_size - dx) <= tol_a / dx);
  CHECK(std::abs(s.min_nearest - dx) <= 2 * tol_x);
  CHECK(std::abs(s.max_nearest - dx) <= 2 * tol_x);
  // The same mesh saved as a .msh file (a 4 x 2 mm plate of 1 mm squares).
  const PointCloud q = read_mesh(kData + "square_quads.msh");
  REQUIRE(q.size() == 8);
  const double tol_q = 4 * dx * node_offset(kData + "square_quads.msh", dx) + 1e-14 * dx * dx;
  for (size_t k = 0; k < q.size(); ++k) CHECK(std::abs(q.area[k] - 1e-6) <= tol_q);
  CHECK(q.region_names == std::vector<std::string>{"plate"});
  REQUIRE(q.set("bottom"));
  CHECK(q.set("bottom")->points.size() == 4);
}

TEST_CASE("meshes: the element areas of curved bodies are the exact areas less the chords' circular segments") {
  // A disk of radius 10 mm: sum of areas = pi r^2 - sum of the rim's segments (the polygon's
  // area), to rounding; and the polygonal error itself is small, about r^2 (2 pi)^3 / (12 N^2).
  const double r = 0.010;
  const PointCloud d = read_mesh(kData + "disk.geo");
  const Chords rim = chords(kData + "disk.geo", {"rim"}, 0, 0, r);
  const double seg = rim.segments, exact = std::numbers::pi * r * r;
  MESSAGE(fmt::format("disk: {} points, area {:.10e} m^2, pi r^2 {:.10e}, {} chords, segments {:.4e} ({:.2e} relative)", d.size(),
                      total_area(d), exact, rim.count, seg, seg / exact));
  CHECK(std::abs(total_area(d) - (exact - seg)) <= 1e-12 * exact);
  // N equal chords cut off N r^2 (t - sin t) / 2 with t = 2 pi / N: r^2 (2 pi)^3 / (12 N^2) to
  // leading order; Gmsh's chords are nearly equal.
  const double N = static_cast<double>(rim.count);
  CHECK(seg == doctest::Approx(r * r * std::pow(2 * std::numbers::pi, 3) / (12 * N * N)).epsilon(0.02));
  CHECK(d.set("rim")->points.size() > 50);
  // Compact tension (ASTM E399 proportions, W = 50 mm): 1.25 W x 1.2 W, less two pin holes of
  // radius W/8 (each mesh hole is its inscribed polygon: the body gains the holes' segments) and
  // the machined notch b x (0.25 W + a), a = 0.45 W.
  const double W = 0.050, a = 0.45 * W, b = 0.0015, rp = 0.125 * W, e = 0.275 * W;
  const PointCloud ct = read_mesh(kExperiments + "compact_tension.geo");
  const double ct_exact = 1.25 * W * 1.2 * W - 2 * std::numbers::pi * rp * rp - b * (0.25 * W + a);
  const double ct_seg = chords(kExperiments + "compact_tension.geo", {"pin_top"}, 0, e, rp).segments +
                        chords(kExperiments + "compact_tension.geo", {"pin_bottom"}, 0, -e, rp).segments;
  MESSAGE(fmt::format("compact tension: {} points, area {:.10e} m^2, exact {:.10e}, segments {:.4e}", ct.size(), total_area(ct), ct_exact, ct_seg));
  CHECK(std::abs(total_area(ct) - (ct_exact + ct_seg)) <= 1e-12 * ct_exact);
  for (const char* name : {"body", "pin_top", "pin_bottom", "notch", "back"}) {
    REQUIRE_MESSAGE(ct.set(name), name);
    CHECK(!ct.set(name)->points.empty());
  }
  for (uint32_t i : ct.set("pin_top")->points) CHECK(std::hypot(ct.x[i], ct.y[i] - e) < rp + 0.002);
  // Notched Brazilian disk: pi R^2 less the slot 2a x b, the rim's segments off.
  const double R = 0.040, an = 0.008, bn = 0.001;
  const PointCloud nd = read_mesh(kExperiments + "notched_disk.geo");
  const double nd_exact = std::numbers::pi * R * R - 2 * an * bn;
  const double nd_seg = chords(kExperiments + "notched_disk.geo", {"load_top", "load_bottom", "rim"}, 0, 0, R).segments;
  MESSAGE(fmt::format("notched disk: {} points, area {:.10e} m^2, exact {:.10e}, segments {:.4e}", nd.size(), total_area(nd), nd_exact, nd_seg));
  CHECK(std::abs(total_area(nd) - (nd_exact - nd_seg)) <= 1e-12 * nd_exact);
  for (uint32_t i : nd.set("load_top")->points) CHECK(nd.y[i] > 0.9 * R);
  const SpacingSummary s = summarize(nd);
  MESSAGE(fmt::format("notched disk spacing: mean {:.4e} m, sqrt(area) {:.4e} .. {:.4e} m, nearest {:.4e} .. {:.4e} m", s.mean_size,
                      s.min_size, s.max_size, s.min_nearest, s.max_nearest));
  CHECK(s.min_size <= s.mean_size);
  CHECK(s.mean_size <= s.max_size);
  CHECK(s.min_nearest > 0);
}

TEST_CASE("meshes: bad meshes give one line naming the file and Gmsh's first error") {
  CHECK(contains(error_of([&] { read_mesh(kData + "syntax_error.geo"); }), "syntax_error.geo: gmsh: '"));
  CHECK(contains(error_of([&] { read_mesh(kData + "syntax_error.geo"); }), "line 4: syntax error"));
  CHECK(contains(error_of([&] { read_mesh(kData + "unmeshable.geo"); }), "unmeshable.geo: gmsh: The 1D mesh seems not to be forming a closed loop"));
  CHECK(contains(error_of([&] { read_mesh(kData + "curves_only.geo"); }), "curves_only.geo: the mesh has no 2D elements"));
  CHECK(contains(error_of([&] { read_mesh(kData + "no_surface.msh"); }), "no_surface.msh: the mesh has no 2D elements"));
  CHECK(contains(error_of([&] { read_mesh(kData + "disk.stl"); }), "expected a Gmsh file, .geo or .msh"));
  // A good mesh still reads after the failures (Gmsh's state was reset).
  CHECK(read_mesh(kData + "square_quads.msh").size() == 8);
}

#else

TEST_CASE("meshes: without Gmsh read_mesh says so in one line") {
  CHECK(!mesh_reader_available());
  CHECK(contains(error_of([&] { read_mesh(kData + "square_quads.msh"); }), "built without Gmsh"));
}

#endif
