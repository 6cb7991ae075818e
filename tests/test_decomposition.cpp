// The decomposition of points over MPI ranks without MPI (decomposition.hpp): every rank's part
// is computed here for 1 to 5 ranks and checked against the whole. Points not on a lattice
// (a jittered grid renumbered along a Hilbert curve): the owned ranges partition the points in
// order, balanced by bond count within one point's weight; each rank's ghosts are exactly the
// other ranks' points within the search radius of its owned points; the local order is the
// global one, so every owned point's family has the same neighbours in the same order; what the
// sends carry is what the receives expect. Lattice strips keep their one run per peer. The
// mixed-precision loops' work units (models/rhs/common.hpp) group rows on a lattice only.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <stdexcept>

#include <fmt/core.h>

#include "pdlab/cloud_neighbors.hpp"
#include "pdlab/config.hpp"
#include "pdlab/decomposition.hpp"
#include "pdlab/error.hpp"
#include "pdlab/neighbors.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/system.hpp"
#include "rhs/common.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

// A jittered nx x ny grid of spacing dx (each point moved by up to `jitter` dx in x and y, its
// area dx^2 scaled by up to 20 %), renumbered along the Hilbert curve, not on a lattice.
Points jittered_cloud(int nx, int ny, double dx, double jitter, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> x, y, area;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      x.push_back((i + 0.5 + jitter * u(gen)) * dx);
      y.push_back((j + 0.5 + jitter * u(gen)) * dx);
      area.push_back(dx * dx * (1 + 0.2 * u(gen)));
    }
  const std::vector<uint32_t> order = hilbert_order(x, y);
  Points P;
  P.n = x.size();
  P.on_lattice = false;
  P.dx = dx;
  P.thickness = 1e-3;
  for (uint32_t k : order) {
    P.x.push_back(x[k]), P.y.push_back(y[k]);
    P.vol.push_back(area[k] * P.thickness);
    P.h.push_back(std::sqrt(area[k]));
    P.rho.push_back(1000), P.E.push_back(1e9), P.G0.push_back(1);
  }
  return P;
}

PointCloud cloud_of(const Points& P) {
  PointCloud c;
  c.x = P.x, c.y = P.y;
  for (double h : P.h) c.area.push_back(h * h);
  return c;
}

double dist2(const Points& P, size_t i, size_t j) {
  const double ex = P.x[j] - P.x[i], ey = P.y[j] - P.y[i];
  return ex * ex + ey * ey;
}

// Every rank's part of P over `ranks`, and the checks every decomposition of points not on a
// lattice must pass. Returns how many (rank, peer) sends are several runs, and how many ranks
// append the anchor.
std::pair<size_t, size_t> check_ranges(const Points& P, double horizon, int ranks) {
  CAPTURE(ranks);
  const std::vector<double> w = cloud_bonds_per_point(P, horizon, true);
  const double radius = cloud_search_radius(P, horizon, true);
  std::vector<Decomposition> D;
  for (int r = 0; r < ranks; ++r) D.push_back(make_cloud_ranges(P, w, radius, r, ranks));
  // The whole's families (cloud_neighbors.hpp's rule): what every owned point's must be.
  const BondFamily B = cloud_bond_family(cloud_of(P), horizon, P.thickness, true);
  const double total = [&] { double s = 0; for (double v : w) s += v; return s; }();
  const double wmax = *std::max_element(w.begin(), w.end());
  size_t next = 0;
  for (int r = 0; r < ranks; ++r) {
    CAPTURE(r);
    const Decomposition& d = D[static_cast<size_t>(r)];
    REQUIRE(d.ranges());
    // Ownership: rank r's range follows rank r - 1's, at least one point each, all ranks agree.
    CHECK(d.row_first == D[0].row_first);
    CHECK(d.first + d.owned_begin == next);
    CHECK(d.owned() == d.owned_by(r));
    CHECK(d.owned() >= 1);
    next += d.owned();
    double mine = 0;
    for (size_t g = next - d.owned(); g < next; ++g) mine += w[g];
    CHECK(std::abs(mine - total / ranks) <= wmax);
    // Held points ascending; owned ones a contiguous run of both numberings.
    CHECK(std::is_sorted(d.held_global.begin(), d.held_global.end()));
    CHECK(std::adjacent_find(d.held_global.begin(), d.held_global.end()) == d.held_global.end());
    for (size_t l = d.owned_begin; l < d.owned_end; ++l) CHECK(d.global_of(l) == d.first + l);
    // Ghosts: exactly the other ranks' points within the radius of an owned point (brute force).
    std::set<size_t> expect;
    for (size_t j = 0; j < P.n; ++j) {
      if (j >= d.first + d.owned_begin && j < d.first + d.owned_end) continue;
      for (size_t i = d.first + d.owned_begin; i < d.first + d.owned_end; ++i)
        if (dist2(P, i, j) <= radius * radius) {
          expect.insert(j);
          break;
        }
    }
    std::set<size_t> ghosts;
    for (size_t l = 0; l < d.held; ++l)
      if (!d.owns(l)) ghosts.insert(d.global_of(l));
    CHECK(ghosts == expect);
    CHECK(d.held == d.owned() + expect.size());
    for (size_t l = 0; l < d.held; ++l) CHECK(d.held_local(d.global_of(l)) == l);
    for (size_t g = 0; g < P.n; ++g)
      if (!expect.count(g) && (g < d.first + d.owned_begin || g >= d.first + d.owned_end)) CHECK(!d.held_local(g));
    // Every owned point's family: its neighbours held, in the same (ascending) local order.
    for (size_t g = d.first + d.owned_begin; g < d.first + d.owned_end; ++g) {
      long prev = -1;
      for (uint32_t k = B.offset[g]; k < B.offset[g + 1]; ++k) {
        const auto l = d.held_local(B.nbr[k]);
        REQUIRE(l);
        CHECK(static_cast<long>(*l) > prev);
        prev = static_cast<long>(*l);
      }
    }
    // The anchor: the whole's point nearest the centroid, held or appended, owned by its range's rank.
    CHECK(d.anchor_global == anchor_point(P));
    CHECK(d.global_of(d.anchor_local) == d.anchor_global);
    CHECK(d.anchor_appended == !d.held_local(d.anchor_global));
    CHECK(d.points() == d.held + d.anchor_appended);
    CHECK(d.anchor_owner == static_cast<int>(std::upper_bound(d.row_first.begin(), d.row_first.end(), d.anchor_global) -
                                             d.row_first.begin()) - 1);
    // halo_bytes: 16 B per ghost.
    CHECK(d.halo_bytes() == 16 * expect.size());
  }
  CHECK(next == P.n);
  size_t multi = 0, appended = 0;
  for (const Decomposition& d : D) {
    appended += d.anchor_appended;
    for (size_t k = 1; k < d.sends.size(); ++k) multi += d.sends[k].peer == d.sends[k - 1].peer;
  }
  // The exchange: what rank q sends rank r (its runs, concatenated in list order) is, point for
  // point, what rank r's receive from q holds; every ghost is received once.
  for (int r = 0; r < ranks; ++r) {
    const Decomposition& d = D[static_cast<size_t>(r)];
    size_t received = 0;
    for (const auto& rv : d.receives) {
      CAPTURE(r);
      CAPTURE(rv.peer);
      std::vector<size_t> sent;
      for (const auto& s : D[static_cast<size_t>(rv.peer)].sends)
        if (s.peer == r)
          for (size_t l = s.begin; l < s.begin + s.count; ++l) {
            CHECK(D[static_cast<size_t>(rv.peer)].owns(l));
            sent.push_back(D[static_cast<size_t>(rv.peer)].global_of(l));
          }
      std::vector<size_t> want;
      for (size_t l = rv.begin; l < rv.begin + rv.count; ++l) want.push_back(d.global_of(l));
      CHECK(sent == want);
      received += rv.count;
    }
    CHECK(received == d.held - d.owned());
    for (const auto& s : d.sends) {  // no send to a rank that posts no receive from here
      const auto& rs = D[static_cast<size_t>(s.peer)].receives;
      CHECK(std::any_of(rs.begin(), rs.end(), [&](const Decomposition::Slice& q) { return q.peer == r; }));
    }
  }
  return {multi, appended};
}

}  // namespace

TEST_CASE("cloud ranges: a partition along the curve, ghosts within the radius, the global order kept") {
  const Points P = jittered_cloud(30, 24, 1e-3, 0.3, 7);
  // The bond counts are the rows of the cloud's own bond family (cloud_neighbors.hpp).
  const std::vector<double> w = cloud_bonds_per_point(P, 3.015e-3, true);
  const BondFamily B = cloud_bond_family(cloud_of(P), 3.015e-3, P.thickness, true);
  for (size_t k = 0; k < P.n; ++k) REQUIRE(w[k] == B.offset[k + 1] - B.offset[k]);
  for (int ranks = 1; ranks <= 5; ++ranks) {
    const auto [multi, appended] = check_ranges(P, 3.015e-3, ranks);
    // A Hilbert range's edge is ragged: some peers need several runs of it (packed by
    // exchange_ghosts).
    if (ranks >= 3) CHECK(multi > 0);
    CHECK(appended < static_cast<size_t>(ranks));  // the anchor's owner holds it
  }
  // Ranges thinner than the radius: ghosts come from several ranks each side, and ranks far from
  // the centre point append it.
  const Points thin = jittered_cloud(24, 6, 1e-3, 0.3, 11);
  CHECK(check_ranges(thin, 3.015e-3, 9).second > 0);
}

TEST_CASE("cloud ranges: bad counts are refused") {
  const Points P = jittered_cloud(2, 2, 1e-3, 0.1, 3);
  const std::vector<double> w(P.n, 1.0);
  CHECK_THROWS_AS(make_cloud_ranges(P, w, 1e-3, 0, 5), std::invalid_argument);  // 4 points, 5 ranks
  CHECK_NOTHROW(make_cloud_ranges(P, w, 1e-3, 3, 4));
  CHECK_THROWS_AS(make_cloud_ranges(P, std::vector<double>(3, 1.0), 1e-3, 0, 2), std::invalid_argument);
  CHECK_THROWS_AS(make_cloud_ranges(P, std::vector<double>(4, NAN), 1e-3, 0, 2), std::invalid_argument);
  // Four points, four ranks: one point each, whatever the weights.
  for (int r = 0; r < 4; ++r) CHECK(make_cloud_ranges(P, {0, 0, 0, 9}, 1e-3, r, 4).owned() == 1);
}

// The refusal a run over ranks (and a study's variant) meets before any rank builds its part: a
// body from a point file needs a point per rank, a lattice a grid row per rank.
TEST_CASE("decomposition_refusal: a point per rank for a point file, a row per rank for a lattice") {
  register_builtin_plugins();
  test::TempDir tmp("decomposition", "refusal");
  const std::string csv = (tmp / "six.csv").string();
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    REQUIRE(f != nullptr);
    std::fprintf(f, "x,y,area\n");
    for (int k = 0; k < 6; ++k) std::fprintf(f, "%g,%g,1e-6\n", 1e-3 * (k % 3), 1e-3 * (k / 3));
    std::fclose(f);
  }
  const std::string rest = "[material]\ngradient = \"homogeneous\"\nE = 8.0e9\nrho = 1000.0\nG0 = 100.0\n"
                           "[time]\nend = 1e-6\ndt = 1e-8\n";
  const ExperimentConfig cloud = load_experiment_text(
      fmt::format("[experiment]\nname = \"six\"\n[geometry]\nshape = \"points\"\nfile = \"{}\"\nthickness = 0.001\n"
                  "[discretization]\nm = 1\n",
                  csv) + rest,
      "six.toml");
  CHECK(!decomposition_refusal(cloud, 6));
  const auto refused = decomposition_refusal(cloud, 7);
  REQUIRE(refused);
  CHECK(refused->file() == "six.toml");
  CHECK(refused->key() == "geometry.file");
  CHECK(refused->message() == "expected at least one point per MPI rank: 7 ranks, 6 points");
  const ExperimentConfig plate = load_experiment_text(
      "[experiment]\nname = \"plate\"\n[geometry]\nlength = 0.01\nwidth = 0.004\n[discretization]\ndx = 1e-3\nm = 3\n" + rest,
      "plate.toml");
  CHECK(!decomposition_refusal(plate, 4));
  REQUIRE(decomposition_refusal(plate, 5));
  CHECK(decomposition_refusal(plate, 5)->key() == "discretization.dx");
}

TEST_CASE("lattice strips: one run per peer, held points one run of the global numbering") {
  const Decomposition d = make_strips(10, 12, 2, 1, 3, 55);
  CHECK(!d.ranges());
  CHECK(d.first == 20);  // rows [2, 10): own rows 4..7 and two ghost rows each side
  CHECK(d.held == 80);
  CHECK(d.owned_begin == 20);
  CHECK(d.owned_end == 60);
  for (size_t l = 0; l < d.held; ++l) CHECK(d.global_of(l) == 20 + l);
  CHECK(!d.held_local(19));
  CHECK(d.held_local(99) == 79u);
  CHECK(d.sends.size() == 2);
  CHECK(d.sends[0].peer != d.sends[1].peer);
  CHECK(d.halo_bytes() == 16 * 40);
}

// The work units of the mixed-precision loops: groups of rows with one template on a lattice;
// the same points not on a lattice go row by row (a rank's numbering of its ghosts moves the
// index offsets the groups are found by).
TEST_CASE("work units: rows grouped on a lattice only") {
  Points P;
  P.nx = 40, P.ny = 12, P.dx = 1e-3, P.n = 480;
  for (int j = 0; j < P.ny; ++j)
    for (int i = 0; i < P.nx; ++i) P.x.push_back((i + 0.5) * P.dx), P.y.push_back((j + 0.5) * P.dx);
  const Families f = cell_list_families(P.x, P.y, 3.01e-3);
  BondFamily B;
  B.offset = f.offset, B.nbr = f.nbr;
  for (size_t i = 0; i < P.n; ++i)
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) B.len.push_back(std::sqrt(dist2(P, i, B.nbr[k])));
  const auto groups = [&](const Points& Q) {
    rhs::Layout<float> L;
    L.build(Q, B);
    size_t g = 0, rows = 0;
    for (const auto& U : L.units) g += U.nrows > 0, rows += U.nrows > 0 ? U.nrows : 1;
    CHECK(rows == Q.n);
    return g;
  };
  CHECK(groups(P) > 0);
  P.on_lattice = false;
  P.h.assign(P.n, P.dx);
  CHECK(groups(P) == 0);
}
