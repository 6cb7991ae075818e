// Strips of grid rows, and ranges of a space-filling curve's points, over MPI ranks
// (decomposition.hpp).
#include "pdlab/decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/core.h>

#include "pdlab/bucket_grid.hpp"
#include "pdlab/cloud_neighbors.hpp"
#include "pdlab/comm.hpp"

namespace pdlab {

size_t anchor_point(const Points& P) {
  const uint32_t n = static_cast<uint32_t>(P.n);
  double mx = 0, my = 0;
  for (uint32_t i = 0; i < n; ++i) mx += P.x[i], my += P.y[i];
  mx /= std::max(1u, n), my /= std::max(1u, n);
  uint32_t c = 0;
  for (uint32_t i = 1; i < n; ++i)
    if (std::hypot(P.x[i] - mx, P.y[i] - my) < std::hypot(P.x[c] - mx, P.y[c] - my)) c = i;
  return c;
}

Decomposition make_strips(int nx, int ny, int halo_rows, int rank, int ranks, size_t anchor_global) {
  if (ranks > ny) throw std::invalid_argument(fmt::format("{} ranks for {} grid rows", ranks, ny));
  std::vector<size_t> first(static_cast<size_t>(ny) + 1);
  for (int j = 0; j <= ny; ++j) first[static_cast<size_t>(j)] = static_cast<size_t>(j) * static_cast<size_t>(nx);
  std::vector<int> start(static_cast<size_t>(ranks) + 1);
  for (int r = 0; r <= ranks; ++r) start[static_cast<size_t>(r)] = static_cast<int>(static_cast<long>(r) * ny / ranks);
  return make_strips(first, start, nx, halo_rows, rank, ranks, anchor_global);
}

std::vector<int> balanced_rows(const std::vector<size_t>& row_first, const std::vector<double>& weight, int ranks) {
  const int ny = static_cast<int>(row_first.size()) - 1;
  if (ranks > ny) throw std::invalid_argument(fmt::format("{} ranks for {} grid rows", ranks, ny));
  std::vector<double> cum(static_cast<size_t>(ny) + 1, 0.0);  // weight of the rows before row j
  for (int j = 0; j < ny; ++j) {
    double w = 0;
    for (size_t k = row_first[static_cast<size_t>(j)]; k < row_first[static_cast<size_t>(j) + 1]; ++k) w += weight[k];
    cum[static_cast<size_t>(j) + 1] = cum[static_cast<size_t>(j)] + w;
  }
  std::vector<int> start(static_cast<size_t>(ranks) + 1, 0);
  start[static_cast<size_t>(ranks)] = ny;
  for (int r = 1; r < ranks; ++r) {
    const double target = cum.back() * r / ranks;
    int j = start[static_cast<size_t>(r) - 1] + 1;
    while (j < ny - (ranks - r) && cum[static_cast<size_t>(j)] < target) ++j;
    start[static_cast<size_t>(r)] = j;
  }
  return start;
}

Decomposition make_strips(const std::vector<size_t>& row_first, const std::vector<int>& row_start, int nx, int halo_rows,
                          int rank, int ranks, size_t anchor_global) {
  const int ny = static_cast<int>(row_first.size()) - 1;
  if (ranks > ny) throw std::invalid_argument(fmt::format("{} ranks for {} grid rows", ranks, ny));
  Decomposition d;
  d.rank = rank, d.ranks = ranks, d.nx = nx, d.ny = ny, d.halo_rows = halo_rows;
  d.row_first = row_first;
  d.row_start = row_start;
  const auto own0 = [&](int r) { return d.row_start[static_cast<size_t>(r)]; };
  const auto own1 = [&](int r) { return d.row_start[static_cast<size_t>(r) + 1]; };
  const auto held0 = [&](int r) { return std::max(0, own0(r) - halo_rows); };
  const auto held1 = [&](int r) { return std::min(ny, own1(r) + halo_rows); };
  const auto at = [&](int row) { return row_first[static_cast<size_t>(row)]; };
  d.held_row0 = held0(rank), d.held_row1 = held1(rank);
  d.first = at(d.held_row0);
  d.held = at(d.held_row1) - d.first;
  d.owned_begin = at(own0(rank)) - d.first;
  d.owned_end = at(own1(rank)) - d.first;
  // Rows of one rank that another holds as ghosts: the intersection of the one's owned rows
  // with the other's held rows (one interval), in local points of the rank that sends or receives.
  for (int q = 0; q < ranks; ++q) {
    if (q == rank) continue;
    const int s0 = std::max(own0(rank), held0(q)), s1 = std::min(own1(rank), held1(q));
    if (s0 < s1 && at(s1) > at(s0)) d.sends.push_back({q, at(s0) - d.first, at(s1) - at(s0)});
    const int r0 = std::max(own0(q), d.held_row0), r1 = std::min(own1(q), d.held_row1);
    if (r0 < r1 && at(r1) > at(r0)) d.receives.push_back({q, at(r0) - d.first, at(r1) - at(r0)});
  }
  d.anchor_global = anchor_global;
  const int arow = static_cast<int>(std::upper_bound(row_first.begin(), row_first.end(), anchor_global) - row_first.begin()) - 1;
  for (int r = 0; r < ranks; ++r)
    if (arow >= own0(r) && arow < own1(r)) d.anchor_owner = r;
  if (const auto l = d.held_local(anchor_global)) {
    d.anchor_local = *l;
  } else {
    d.anchor_appended = true;
    d.anchor_local = d.held;
  }
  return d;
}

namespace {
// For each owned point i of the range [b, e) of P, f(i, j) for every point j outside it within
// `radius` (inclusive) of i, j ascending per i.
template <class F>
void near_outside(const Points& P, size_t b, size_t e, double radius, F&& f) {
  const detail::BucketGrid g(P.x, P.y, radius);
  const double r2 = radius * radius;
  std::vector<uint32_t> row;
  for (size_t i = b; i < e; ++i) {
    row.clear();
    const long cx = g.cell_of[i] % g.ncx, cy = g.cell_of[i] / g.ncx;
    for (long ring = 0; ring <= 1; ++ring)
      g.ring(cx, cy, ring, [&](uint32_t j) {
        if (j >= b && j < e) return;
        const double ex = P.x[j] - P.x[i], ey = P.y[j] - P.y[i];
        if (ex * ex + ey * ey <= r2) row.push_back(j);
      });
    std::sort(row.begin(), row.end());
    for (uint32_t j : row) f(i, j);
  }
}
}  // namespace

// The points' sides: their own h, or dx on a lattice.
static std::vector<double> sides(const Points& P) { return P.h.empty() ? std::vector<double>(P.n, P.dx) : P.h; }

double cloud_search_radius(const Points& P, double horizon, bool partial_volume) {
  return cloud_search_radius(sides(P), horizon, partial_volume);
}

std::vector<double> cloud_bonds_per_point(const Points& P, double horizon, bool partial_volume) {
  const Families f = cloud_families(P.x, P.y, sides(P), horizon, partial_volume);  // the families System builds
  std::vector<double> bonds(P.n, 0.0);
  for (size_t i = 0; i < P.n; ++i) bonds[i] = f.offset[i + 1] - f.offset[i];
  return bonds;
}

Decomposition make_cloud_ranges(const Points& whole, const std::vector<double>& bonds_per_point, double search_radius,
                                int rank, int ranks) {
  const size_t n = whole.n;
  if (ranks < 1 || rank < 0 || rank >= ranks) throw std::invalid_argument(fmt::format("rank {} of {}", rank, ranks));
  if (n < static_cast<size_t>(ranks)) throw std::invalid_argument(fmt::format("{} ranks for {} points", ranks, n));
  if (bonds_per_point.size() != n) throw std::invalid_argument(fmt::format("{} weights for {} points", bonds_per_point.size(), n));
  for (double w : bonds_per_point)
    if (!(w >= 0) || !std::isfinite(w)) throw std::invalid_argument(fmt::format("a point weight of {}", w));
  if (!(search_radius >= 0) || !std::isfinite(search_radius))
    throw std::invalid_argument(fmt::format("a search radius of {}", search_radius));
  Decomposition d;
  d.rank = rank, d.ranks = ranks, d.radius = search_radius;
  std::vector<size_t> each(n + 1);  // every point a "row" of its own: balanced_rows cuts between points
  for (size_t k = 0; k <= n; ++k) each[k] = k;
  const std::vector<int> start = balanced_rows(each, bonds_per_point, ranks);
  d.row_first.resize(static_cast<size_t>(ranks) + 1);
  d.row_start.resize(static_cast<size_t>(ranks) + 1);
  for (int r = 0; r <= ranks; ++r) {
    d.row_first[static_cast<size_t>(r)] = static_cast<size_t>(start[static_cast<size_t>(r)]);
    d.row_start[static_cast<size_t>(r)] = r;
  }
  const auto owner = [&](size_t g) {
    return static_cast<int>(std::upper_bound(d.row_first.begin(), d.row_first.end(), g) - d.row_first.begin()) - 1;
  };
  const size_t b = d.row_first[static_cast<size_t>(rank)], e = d.row_first[static_cast<size_t>(rank) + 1];
  // Ghosts (held points outside the range), and for each peer the owned points it holds as its
  // ghosts: the distance test is symmetric, so they are the owned points near one of its points.
  std::vector<uint8_t> ghost(n, 0);
  std::vector<std::pair<int, size_t>> wanted;  // (peer, owned point)
  near_outside(whole, b, e, search_radius, [&](size_t i, size_t j) {
    ghost[j] = 1;
    wanted.emplace_back(owner(j), i);
  });
  for (size_t g = 0; g < b; ++g)
    if (ghost[g]) d.held_global.push_back(g);
  d.owned_begin = d.held_global.size();
  for (size_t g = b; g < e; ++g) d.held_global.push_back(g);
  d.owned_end = d.held_global.size();
  for (size_t g = e; g < n; ++g)
    if (ghost[g]) d.held_global.push_back(g);
  d.held = d.held_global.size();
  d.first = b - d.owned_begin;
  std::sort(wanted.begin(), wanted.end());
  wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
  for (size_t k = 0; k < wanted.size(); ++k) {  // runs of consecutive points, per peer in ascending order
    const auto [q, i] = wanted[k];
    if (k > 0 && wanted[k - 1].first == q && wanted[k - 1].second + 1 == i)
      ++d.sends.back().count;
    else
      d.sends.push_back({q, i - d.first, 1});
  }
  for (int q = 0; q < ranks; ++q) {  // a peer's points held here: one run of the local numbering
    if (q == rank) continue;
    const auto lo = std::lower_bound(d.held_global.begin(), d.held_global.end(), d.row_first[static_cast<size_t>(q)]);
    const auto hi = std::lower_bound(lo, d.held_global.end(), d.row_first[static_cast<size_t>(q) + 1]);
    if (hi > lo) d.receives.push_back({q, static_cast<size_t>(lo - d.held_global.begin()), static_cast<size_t>(hi - lo)});
  }
  d.anchor_global = anchor_point(whole);
  d.anchor_owner = owner(d.anchor_global);
  if (const auto l = d.held_local(d.anchor_global)) {
    d.anchor_local = *l;
  } else {
    d.anchor_appended = true;
    d.anchor_local = d.held;
  }
  return d;
}

Points held_points(const Points& G, const Decomposition& d) {
  Points P;
  P.nx = G.nx, P.ny = G.ny, P.dx = G.dx, P.thickness = G.thickness, P.x0 = G.x0, P.y0 = G.y0;
  P.n = d.points();
  const auto take = [&](const std::vector<double>& from, std::vector<double>& to) {
    to.resize(P.n);
    for (size_t i = 0; i < P.n; ++i) to[i] = from[d.global_of(i)];
  };
  take(G.x, P.x), take(G.y, P.y), take(G.vol, P.vol), take(G.rho, P.rho), take(G.E, P.E), take(G.G0, P.G0);
  P.on_lattice = G.on_lattice;
  if (!G.h.empty()) take(G.h, P.h);
  P.anchor = d.anchor_local;
  return P;
}

void exchange_ghosts(const Decomposition& d, double* data, size_t comps) {
  static thread_local std::vector<comm::Transfer> sends, receives;  // no allocation per evaluation
  static thread_local std::vector<double> packed;                    // (once sized)
  sends.clear(), receives.clear();
  const std::vector<Decomposition::Slice>& S = d.sends;
  const auto run_end = [&](size_t a) {  // the end of the slices to S[a]'s peer
    size_t b = a + 1;
    while (b < S.size() && S[b].peer == S[a].peer) ++b;
    return b;
  };
  size_t need = 0;
  for (size_t a = 0, b; a < S.size(); a = b)
    if ((b = run_end(a)) > a + 1)
      for (size_t k = a; k < b; ++k) need += comps * S[k].count;
  if (packed.size() < need) packed.resize(need);
  double* at = packed.data();
  for (size_t a = 0, b; a < S.size(); a = b) {
    if ((b = run_end(a)) == a + 1) {  // one run (always so for strips): sent in place
      sends.push_back({S[a].peer, data + comps * S[a].begin, comps * S[a].count});
      continue;
    }
    double* const from = at;
    for (size_t k = a; k < b; ++k) at = std::copy(data + comps * S[k].begin, data + comps * (S[k].begin + S[k].count), at);
    sends.push_back({S[a].peer, from, static_cast<size_t>(at - from)});
  }
  for (const auto& r : d.receives) receives.push_back({r.peer, data + comps * r.begin, comps * r.count});
  comm::exchange(sends, receives);
}

}  // namespace pdlab
