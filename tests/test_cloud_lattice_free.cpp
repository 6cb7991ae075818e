// The lattice's users on a point set on no lattice (Points::on_lattice false, spacing per point:
// cloud_geometry.hpp): near points, pieces, boundary points, the body's edge, the crack tracker's
// damage front and branching, the edge layer of the loads and their total force, the J-integral
// probe on a body from a point file, and the crack observer through a run on a mesh. Point sets
// built by hand (a square grid and a jittered one, stored as clouds) and, in a build with Gmsh,
// meshes (tests/data/mesh/disk.geo, plate_triangles.geo). A square grid stored as a cloud must
// give what the lattice gives.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include <fmt/core.h>

#include "pdlab/cloud_geometry.hpp"
#include "pdlab/config.hpp"
#include "pdlab/cracks.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/load_helpers.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"
#include "k_field.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

constexpr double kDx = 0.5e-3, kThick = 1e-3;

// The full nx x ny lattice of spacing kDx from (0, 0).
Points lattice(int nx, int ny) {
  Points P;
  P.nx = nx, P.ny = ny, P.dx = kDx, P.thickness = kThick, P.n = static_cast<size_t>(nx) * ny;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) P.x.push_back((i + 0.5) * kDx), P.y.push_back((j + 0.5) * kDx);
  P.vol.assign(P.n, kDx * kDx * kThick);
  P.rho.assign(P.n, 1000.0), P.E.assign(P.n, 1e9), P.G0.assign(P.n, 10.0);
  return P;
}

// The same points as a point set on no lattice, each moved by up to `jitter` spacings in x and y
// (uniform), with its cell's area: what a point source gives (model.hpp's Points fields).
Points cloud(int nx, int ny, double jitter, unsigned seed = 7) {
  Points P = lattice(nx, ny);
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-jitter * kDx, jitter * kDx);
  for (size_t k = 0; k < P.n; ++k) P.x[k] += u(gen), P.y[k] += u(gen);
  P.on_lattice = false, P.nx = P.ny = 0;
  P.h.assign(P.n, kDx);
  return P;
}

// A point set on no lattice from a PointCloud (one point per mesh element, its area).
Points from_cloud(const PointCloud& c) {
  Points P;
  P.n = c.size(), P.x = c.x, P.y = c.y, P.thickness = kThick, P.on_lattice = false;
  double area = 0;
  for (size_t k = 0; k < P.n; ++k) {
    P.vol.push_back(c.area[k] * kThick), P.h.push_back(std::sqrt(c.area[k]));
    area += c.area[k];
  }
  P.dx = std::sqrt(area / static_cast<double>(P.n));
  P.x0 = *std::min_element(P.x.begin(), P.x.end()), P.y0 = *std::min_element(P.y.begin(), P.y.end());
  return P;
}

bool outer(const Points& L, size_t k) {
  const int i = L.col(k), j = L.row(k);
  return i == 0 || j == 0 || i == L.nx - 1 || j == L.ny - 1;
}

}  // namespace

TEST_CASE("cloud geometry: a square grid stored as a cloud has the lattice's 8-neighbourhood, pieces and boundary") {
  const Points L = lattice(24, 14), C = cloud(24, 14, 0.0);
  const NearPoints N = near_points(C);
  for (size_t k = 0; k < L.n; ++k) {
    std::vector<uint32_t> want;
    for (int b = -1; b <= 1; ++b)
      for (int a = -1; a <= 1; ++a)
        if ((a || b) && L.at(L.col(k) + a, L.row(k) + b) >= 0) want.push_back(static_cast<uint32_t>(L.at(L.col(k) + a, L.row(k) + b)));
    std::sort(want.begin(), want.end());
    REQUIRE(std::vector<uint32_t>(N.nbr.begin() + N.offset[k], N.nbr.begin() + N.offset[k + 1]) == want);
  }
  const std::vector<uint8_t> edge = boundary_flags(C, N);
  for (size_t k = 0; k < L.n; ++k) CHECK(static_cast<bool>(edge[k]) == outer(L, k));
  CHECK(count_pieces(C) == 1);
}

TEST_CASE("cloud geometry: on a jittered grid the boundary points are exactly the outer layer, and a one-cell gap splits the pieces") {
  // Jitter of a tenth of a spacing: the 8-neighbourhood's points stay within 1.70 dx < 1.75 dx
  // and the next ring beyond 1.80 dx (cloud_geometry.hpp's kNearFactor).
  for (unsigned seed : {1u, 2u, 3u}) {
    const Points L = lattice(30, 16), C = cloud(30, 16, 0.1, seed);
    const std::vector<uint8_t> edge = boundary_flags(C, near_points(C));
    size_t wrong = 0;
    for (size_t k = 0; k < L.n; ++k) wrong += static_cast<bool>(edge[k]) != outer(L, k);
    CHECK(wrong == 0);
    CHECK(count_pieces(C) == 1);
  }
  // Two blocks with one empty column between them: two pieces, as on the lattice.
  const Points C = cloud(21, 10, 0.1);
  Points T = C;
  T.x.clear(), T.y.clear(), T.vol.clear(), T.h.clear();
  for (size_t k = 0; k < C.n; ++k)
    if (k % 21 != 10) T.x.push_back(C.x[k]), T.y.push_back(C.y[k]), T.vol.push_back(C.vol[k]), T.h.push_back(C.h[k]);
  T.n = T.x.size();
  CHECK(count_pieces(T) == 2);
}

TEST_CASE("cloud geometry: a crack end is on the body's edge where the lattice's rule says, but in a band of 0.13 dx at its threshold") {
  const Points L = lattice(40, 20), C = cloud(40, 20, 0.0), J = cloud(40, 20, 0.1);
  const PointIndex I(C);
  // Along lines across the plate, away from the corners. The lattice's rule: within dx/2 of the
  // nearest edge. The cloud's (on_cloud_edge): its outermost place h beyond the end is covered
  // by the disks of radius h around the outer points, h/2 inside the edge, which reach from
  // h/2 beyond the edge (in line with a point) to sqrt(3)/2 h - h/2 = 0.37 h (between two): an
  // end at depth d is on the edge for d < h/2 or d < 0.63 h, depending on where it lies along
  // the edge. On the jittered grid (points moved by up to dx/10) the band widens by the jitter.
  size_t checked = 0;
  for (int n = -6; n <= 40; ++n) {
    const double f = 0.1 * n, d = f * kDx;
    for (const Point2& e : {Point2{d, 5e-3}, Point2{20e-3 - d, 4.25e-3}, Point2{7e-3, d}, Point2{9.1e-3, 10e-3 - d}}) {
      if (f < 0.45 || f > 0.65) {
        CHECK_MESSAGE(on_body_edge(C, e) == on_body_edge(L, e), fmt::format("{} {}", e[0] / kDx, e[1] / kDx));
        ++checked;
      }
      if (f < 0.35 || f > 0.85) CHECK(on_body_edge(J, e) == on_body_edge(L, e));
    }
  }
  CHECK(checked > 150);
  CHECK(on_body_edge(C, {-1.0, 0.0}));  // far outside: no point covers it
  CHECK_FALSE(on_cloud_edge(C, I, 10e-3, 5e-3));
}

namespace {

// Damage 0.8 on the points within one spacing of a segment of the polyline `line` whose foot on
// it lies between its ends (a band of square ends, so the level's crossing lies within a spacing
// of the line's last point), 0 elsewhere.
std::vector<double> band(const Points& P, const std::vector<Point2>& line) {
  std::vector<double> D(P.n, 0.0);
  for (size_t i = 0; i < P.n; ++i)
    for (size_t s = 0; s + 1 < line.size(); ++s) {
      const Point2 a = line[s], b = line[s + 1];
      const double vx = b[0] - a[0], vy = b[1] - a[1];
      const double t = ((P.x[i] - a[0]) * vx + (P.y[i] - a[1]) * vy) / (vx * vx + vy * vy);
      if (t >= 0 && t <= 1 && std::hypot(a[0] + t * vx - P.x[i], a[1] + t * vy - P.y[i]) <= kDx) D[i] = 0.8;
    }
  return D;
}

}  // namespace

TEST_CASE("crack tracking on a cloud: an imposed damage band along a known line gives its tip and length within a spacing") {
  // A 20 x 10 mm jittered cloud at 0.5 mm; an edge pre-crack from (0, 5) mm to (6, 5) mm (its
  // left end on the edge, its right end a tip), and damage bands: the pre-crack's own at t = 0,
  // then one grown along a straight line inclined at 20 degrees to (14.93, 8.25) mm.
  const Points P = cloud(40, 20, 0.1);
  const Point2 from{0, 5e-3}, to{6e-3, 5e-3};
  const double grown = 9.5e-3, angle = 20 * std::numbers::pi / 180;
  const Point2 tip{to[0] + grown * std::cos(angle), to[1] + grown * std::sin(angle)};
  CHECK(on_body_edge(P, from));
  CHECK_FALSE(on_body_edge(P, to));
  const double level = 0.5, horizon = 3 * kDx;
  const NearPoints N = near_points(P);
  const auto front = [&](const std::vector<double>& D) {
    const std::vector<uint8_t> region = crack_region(P, D, level, from, to, &N);
    const auto f = damage_front(P, D, level, region, to, {1, 0}, std::nullopt, horizon, &N);
    REQUIRE(f);
    return *f;
  };
  const DamageFront f0 = front(band(P, {from, to})), f1 = front(band(P, {from, to, tip}));
  // The front lies within a spacing of the band's known end: the last damaged point lies within
  // a spacing behind it, the level's crossing 3/8 of the way on to the next point (damage linear
  // between 0.8 and 0, level 0.5).
  MESSAGE(fmt::format("front at t = 0: {:.3f} mm from the end; grown: ({:.3f}, {:.3f}) mm against ({:.3f}, {:.3f}) mm",
                      f0.distance * 1e3, f1.position[0] * 1e3, f1.position[1] * 1e3, tip[0] * 1e3, tip[1] * 1e3));
  CHECK(std::abs(f0.distance) <= kDx);
  CHECK(std::hypot(f1.position[0] - tip[0], f1.position[1] - tip[1]) <= kDx);
  // The length the crack observer reports: the pre-crack's plus the growth of its front.
  const double length = 6e-3 + (f1.distance - f0.distance);
  CHECK(std::abs(length - (6e-3 + grown)) <= kDx);
  // The same front without the caller's near points (the functions build them).
  const std::vector<double> D1 = band(P, {from, to, tip});
  const auto g = damage_front(P, D1, level, crack_region(P, D1, level, from, to), to, {1, 0}, std::nullopt, horizon);
  REQUIRE(g);
  CHECK(g->distance == f1.distance);
  // No branch on a single band; a fork at (12, 5) mm into two bands 60 degrees apart. The place
  // reported is the centroid of the last bin (max(2 dx, horizon) = 1.5 mm of distance from the
  // tip end) whose points form one group: the bands' points part once the gap between them (the
  // distance past the fork, at 60 degrees) exceeds their width 2 dx plus the near distance
  // 1.75 dx, about 1.9 mm past it, so the place lies within two bins of the fork, and the cloud's
  // within a bin of the lattice's.
  CHECK_FALSE(branch_point(P, crack_region(P, D1, level, from, to, &N), to, {1, 0}, std::nullopt, horizon, &N));
  const Point2 fork{12e-3, 5e-3}, up{19.5e-3, 9.33e-3}, down{19.5e-3, 0.67e-3};
  std::vector<double> Y = band(P, {from, to, fork, up});
  const std::vector<double> lower = band(P, {fork, down});
  for (size_t i = 0; i < P.n; ++i) Y[i] = std::max(Y[i], lower[i]);
  const auto b = branch_point(P, crack_region(P, Y, level, from, to, &N), to, {1, 0}, std::nullopt, horizon, &N);
  REQUIRE(b);
  const Points L = lattice(40, 20);
  std::vector<double> YL = band(L, {from, to, fork, up});
  const std::vector<double> lowerL = band(L, {fork, down});
  for (size_t i = 0; i < L.n; ++i) YL[i] = std::max(YL[i], lowerL[i]);
  const auto bl = branch_point(L, crack_region(L, YL, level, from, to), to, {1, 0}, std::nullopt, horizon);
  REQUIRE(bl);
  MESSAGE(fmt::format("branch point: cloud ({:.3f}, {:.3f}) mm, lattice ({:.3f}, {:.3f}) mm, fork (12, 5) mm",
                      (*b)[0] * 1e3, (*b)[1] * 1e3, (*bl)[0] * 1e3, (*bl)[1] * 1e3));
  const double bin = std::max(2 * kDx, horizon);
  CHECK(std::hypot((*b)[0] - fork[0], (*b)[1] - fork[1]) <= 2 * bin);
  CHECK(std::hypot((*b)[0] - (*bl)[0], (*b)[1] - (*bl)[1]) <= bin);
}

TEST_CASE("edge layer on a cloud: the outer row or column of a grid stored as a cloud, jittered or not") {
  for (double jitter : {0.0, 0.1}) {
    const Points L = lattice(40, 20), C = cloud(40, 20, jitter);
    for (const std::string edge : {"top", "bottom", "left", "right"}) {
      const std::vector<uint32_t> a = points_on_edge(L, edge, 2.2e-3, 7.6e-3), b = points_on_edge(C, edge, 2.2e-3, 7.6e-3);
      if (jitter == 0) CHECK(a == b);
      // Jittered: the same outer row or column, the span read on the moved positions.
      const std::vector<uint32_t> all = points_on_edge(C, edge, -1.0, 1.0);
      for (uint32_t i : all) {
        const int c = L.col(i), r = L.row(i);
        CHECK((edge == "top" ? r == 19 : edge == "bottom" ? r == 0 : edge == "left" ? c == 0 : c == 39));
      }
      CHECK(all.size() == (edge == "top" || edge == "bottom" ? 40u : 20u));
    }
  }
}

namespace {

ExperimentConfig loads_config(const std::string& loads) {
  register_builtin_plugins();
  return load_experiment_text(
      "[experiment]\nname = \"cloud\"\n[geometry]\nlength = 0.020\nwidth = 0.010\nthickness = 0.001\n"
      "[discretization]\ndx = 0.0005\nm = 3\n[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\n"
      "G0 = 50.0\n[model]\nfracture = false\n[time]\nend = 1.0e-6\nsafety = 0.5\n" + loads,
      "cloud.toml");
}

// The total force [N] of load `k` of the file on the points P at factor 1.
std::array<double, 2> total_force(const ExperimentConfig& cfg, size_t k, const Points& P) {
  const LoadSpec& spec = cfg.loads[k];
  std::unique_ptr<Load> load = Registry<Load>::instance().find(spec.kind)->make(spec.params);
  const std::vector<uint32_t> idx = load->select({P, cfg, spec, "load[0]"});
  std::vector<double> f(2 * idx.size(), 0.0), u(2 * P.n, 0.0);
  double factor = 1;
  REQUIRE(load->force_density(1.0, {idx, P, u.data(), u.data()}, f.data(), factor));
  std::array<double, 2> F{};
  for (size_t q = 0; q < idx.size(); ++q) F[0] += f[2 * q] * P.vol[idx[q]], F[1] += f[2 * q + 1] * P.vol[idx[q]];
  return F;
}

}  // namespace

TEST_CASE("loads on a cloud of unequal cells: a traction's and a pressure profile's total force are the edge's integral") {
  // Unequal cells: every point's area scaled by a factor in [0.7, 1.3] (a cloud's cells differ).
  Points C = cloud(40, 20, 0.1);
  for (size_t k = 0; k < C.n; ++k) {
    const double s = 0.7 + 0.6 * static_cast<double>((k * 7919) % 101) / 100;
    C.vol[k] *= s, C.h[k] = std::sqrt(C.vol[k] / C.thickness);
  }
  // Traction t on [a, b] of the top edge: t (b - a) thickness in total (to rounding).
  const ExperimentConfig t = loads_config("[[load]]\nkind = \"traction\"\nedge = \"top\"\nspan = [0.003, 0.015]\n"
                                          "traction = [2.0e6, -3.0e6]\n");
  const auto F = total_force(t, 0, C);
  CHECK(F[0] == doctest::Approx(2.0e6 * 0.012 * kThick).epsilon(1e-12));
  CHECK(F[1] == doctest::Approx(-3.0e6 * 0.012 * kThick).epsilon(1e-12));
  // The profile's integral over the layer's span (the stretches tile it): the layer of the top
  // edge runs from its first point's x less half its spacing to its last's plus half.
  const ExperimentConfig p = loads_config("[[load]]\nkind = \"pressure_profile\"\nedge = \"top\"\n"
                                          "profile = [[0.002, 0.0], [0.008, 3.0e6], [0.0123, 1.0e6]]\n");
  const auto G = total_force(p, 0, C);
  const double integral = 0.5 * 3.0e6 * 0.006 + 0.5 * (3.0e6 + 1.0e6) * 0.0043;  // [Pa m], inside the layer's span
  CHECK(G[0] == 0.0);
  CHECK(-G[1] == doctest::Approx(integral * kThick).epsilon(1e-12));
}

TEST_CASE("meshed disk: its rim elements are boundary points, no interior point is, one piece, every rim place on the edge") {
  if (!mesh_reader_available()) {
    MESSAGE("built without Gmsh: skipped");
    return;
  }
  const PointCloud m = read_mesh(std::string(PDLAB_TEST_DATA) + "/mesh/disk.geo");
  const Points P = from_cloud(m);
  const double R = 0.010;
  const std::vector<uint8_t> edge = boundary_flags(P, near_points(P));
  const PointSet* rim = m.set("rim");
  REQUIRE(rim);
  // Every element with an edge on the rim is a boundary point.
  size_t missed = 0;
  for (uint32_t i : rim->points) missed += !edge[i];
  CHECK(missed == 0);
  // No point deeper than one and a half of its own spacings from the rim is.
  size_t deep = 0, flagged = 0;
  for (size_t i = 0; i < P.n; ++i) {
    flagged += edge[i];
    if (edge[i] && R - std::hypot(P.x[i], P.y[i]) > 1.5 * P.spacing(i)) ++deep;
  }
  MESSAGE(fmt::format("disk: {} points, {} on the rim, {} boundary points", P.n, rim->points.size(), flagged));
  CHECK(deep == 0);
  CHECK(count_pieces(P) == 1);
  const PointIndex I(P);
  size_t inside = 0;
  for (int a = 0; a < 36; ++a) {
    const double t = a * std::numbers::pi / 18;
    CHECK(on_cloud_edge(P, I, R * std::cos(t), R * std::sin(t)));                        // on the rim
    inside += !on_cloud_edge(P, I, (R - 3 * P.dx) * std::cos(t), (R - 3 * P.dx) * std::sin(t));  // three spacings in
  }
  CHECK(inside == 36);
}

namespace {

// A 32 x 32 mm plate at 0.25 mm as a point file: the lattice's cell centres moved by up to a
// tenth of a spacing (uniform), each with its cell's area; an edge crack from the left edge to
// the centre, horizon 4 mean spacings (1 mm); J-integral probes around the tip.
std::string k_field_plate(const std::string& geometry) {
  return geometry + R"(
[material]
gradient = "homogeneous"
E = 3.0e9
rho = 1200.0
G0 = 100.0
[model]
fracture = false
rhs = "bond_based"
[[crack]]
from = [0.0, 0.016]
to = [0.016, 0.016]
[time]
end = 1.0e-6
dt = 1.0e-8
[[probe]]
name = "r7"
kind = "j_integral"
point = [0.016, 0.016]
radius = 0.007
[[probe]]
name = "r12"
kind = "j_integral"
crack = 0
radius = 0.012
[[probe]]
name = "inside"
kind = "j_integral"
point = [0.016, 0.016]
radius = 0.016
)";
}

// Every probe of the file on the analytic field about the tip at (16, 16) mm (k_field.hpp).
std::map<std::string, test::KFieldJ> k_field_sample(const ExperimentConfig& cfg, double K, double E, double nu) {
  return test::sample_k_field(cfg, K, E, nu, {0.016, 0.016});
}

}  // namespace

// Reference: J = K^2 / E (Irwin, plane stress). Tolerance, set before the first run: 5% for J's
// static terms (J less the inertia term, as tests/test_j_integral.cpp explains) at each radius and
// between the two radii, the lattice test's criterion, since the errors have the same sources (the
// surface effect at the crack faces, of the order of the horizon over the radius; the discrete
// stiffness, 1.9% low at m = 4 on the lattice); the jitter changes each point's stiffness by a few
// percent at random, which the thousands of points of the disk average out. And within 3% of the
// same plate on the lattice, whose errors the cloud shares. The disk check: a disk touching the
// plate's edges is valid, one reaching 0.5 mm (two spacings) past them is not.
TEST_CASE("j_integral on a cloud: the mode-I K-field on a jittered point file gives J = K^2 / E, as on the lattice") {
  register_builtin_plugins();
  test::TempDir dir("cloud_lattice_free", "j");
  const Points P = cloud(128, 128, 0.1, 11);
  std::string csv = "x,y,area\n";
  for (size_t k = 0; k < P.n; ++k) csv += fmt::format("{:.17g},{:.17g},{:.17g}\n", P.x[k] * 0.5, P.y[k] * 0.5, 0.0625e-6);
  test::write_text(dir / "plate.csv", csv);
  const std::string points_geometry = "[experiment]\nname = \"j_cloud\"\n[geometry]\nshape = \"points\"\nfile = \"plate.csv\"\n"
                                      "thickness = 0.001\n[discretization]\nm = 4\n";
  const std::string lattice_geometry = "[experiment]\nname = \"j_lattice\"\n[geometry]\nlength = 0.032\nwidth = 0.032\n"
                                       "thickness = 0.001\n[discretization]\ndx = 0.25e-3\nm = 4\n";
  const double E = 3.0e9, K = 0.2e6, ref = K * K / E;
  const ExperimentConfig cc = load_experiment_text(k_field_plate(points_geometry), (dir / "j.toml").string());
  const auto c = k_field_sample(cc, K, E, 1.0 / 3.0);  // the bond-based 2D model's nu = 1/3
  const auto l = k_field_sample(load_experiment_text(k_field_plate(lattice_geometry), (dir / "l.toml").string()), K, E, 1.0 / 3.0);
  REQUIRE(c.at("r7").valid);
  REQUIRE(c.at("r12").valid);
  CHECK(c.at("inside").valid);
  const auto stat = [](const test::KFieldJ& v) { return v.J - v.kinetic; };
  const auto rel = [](double a, double b) { return std::abs(a - b) / std::abs(b); };
  MESSAGE(fmt::format("static terms: cloud J(7 mm) = {:.4f}, J(12 mm) = {:.4f}; lattice {:.4f}, {:.4f}; K^2/E = {:.4f} J/m^2",
                      stat(c.at("r7")), stat(c.at("r12")), stat(l.at("r7")), stat(l.at("r12")), ref));
  CHECK(rel(stat(c.at("r7")), ref) < 0.05);
  CHECK(rel(stat(c.at("r12")), ref) < 0.05);
  CHECK(rel(stat(c.at("r12")), stat(c.at("r7"))) < 0.05);
  CHECK(rel(stat(c.at("r7")), stat(l.at("r7"))) < 0.03);
  CHECK(rel(stat(c.at("r12")), stat(l.at("r12"))) < 0.03);
  // A disk reaching 0.5 mm past the edge: invalid on the cloud (refused at set-up on the lattice).
  const std::string out = k_field_plate(points_geometry) + "[[probe]]\nname = \"out\"\nkind = \"j_integral\"\n"
                                                           "point = [0.016, 0.016]\nradius = 0.0165\n";
  CHECK_FALSE(k_field_sample(load_experiment_text(out, (dir / "o.toml").string()), K, E, 1.0 / 3.0).at("out").valid);
}

// Through a run (run_experiment) on a body from a triangle mesh (tests/data/mesh/plate_triangles.geo,
// 80 x 40 mm, 1 mm triangles): the crack observer finds the edge crack's one tip (its mouth on the
// edge) and the central crack's two, their lengths at t = 0 are the pre-cracks', and the J-integral
// probe is valid around the tip and invalid on a disk leaving the plate by 3 mm.
TEST_CASE("crack observer and J-integral probe through a run on a mesh body: tips, lengths, the disk check") {
  if (!mesh_reader_available()) {
    MESSAGE("built without Gmsh: skipped");
    return;
  }
  register_builtin_plugins();
  const std::string text = "[experiment]\nname = \"mesh_cracks\"\n[geometry]\nshape = \"mesh\"\nfile = \"" +
                           std::string(PDLAB_TEST_DATA) + "/mesh/plate_triangles.geo\"\nthickness = 0.001\n"
                           "[discretization]\nm = 3\n[material]\ngradient = \"homogeneous\"\nE = 3.0e9\nrho = 1200.0\n"
                           "G0 = 100.0\n[model]\nfracture = true\n[time]\nend = 1.0e-7\ndt = 2.0e-8\n"
                           "[[crack]]\nfrom = [0.0, 0.020]\nto = [0.020, 0.020]\n"
                           "[[crack]]\nfrom = [0.050, 0.010]\nto = [0.060, 0.010]\n"
                           "[[probe]]\nname = \"tip\"\nkind = \"j_integral\"\ncrack = 0\nradius = 0.008\n"
                           "[[probe]]\nname = \"out\"\nkind = \"j_integral\"\npoint = [0.075, 0.030]\nradius = 0.008\n";
  RunOptions opt;
  opt.quiet = true, opt.plots = false;
  const RunResult r = run_experiment(load_experiment_text(text, "mesh_cracks.toml"), opt);
  REQUIRE(r.exit_code == kExitOk);
  const nlohmann::json& c = r.summary.at("crack").at("cracks");
  REQUIRE(c.size() == 2);
  REQUIRE(c[0].at("tips").size() == 1);
  CHECK(c[0]["tips"][0]["end"] == nlohmann::json({0.020, 0.020}));
  CHECK(c[1].at("tips").size() == 2);
  CHECK(c[0]["length"].get<double>() == doctest::Approx(0.020).epsilon(1e-12));
  CHECK(c[1]["length"].get<double>() == doctest::Approx(0.010).epsilon(1e-12));
  const nlohmann::json& p = r.summary.at("probes");
  CHECK(p.at("tip").at("valid").get<bool>());
  CHECK_FALSE(p.at("out").at("valid").get<bool>());
  CHECK(test::contains(p["out"]["note"].get<std::string>(), "leaves the body"));
}
