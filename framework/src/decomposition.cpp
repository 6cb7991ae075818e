// Strips of grid rows over MPI ranks (decomposition.hpp).
#include "pdlab/decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/core.h>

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
  sends.clear(), receives.clear();
  for (const auto& s : d.sends) sends.push_back({s.peer, data + comps * s.begin, comps * s.count});
  for (const auto& r : d.receives) receives.push_back({r.peer, data + comps * r.begin, comps * r.count});
  comm::exchange(sends, receives);
}

}  // namespace pdlab
