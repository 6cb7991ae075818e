// A bucket grid over a point set (counting sort into square cells), shared by every search over
// points not on a lattice: the neighbour search of point clouds (cloud_neighbors.cpp), their
// nearest-neighbour spacing (point_source.cpp), named sets as regions (shapes.cpp), ghosts
// (decomposition.cpp) and the radius searches of cloud_geometry.hpp.
// The cell side is at least `min_cell` and large enough that there are at most about 4 cells per
// point, so a far-flung cloud with a small radius cannot ask for an enormous grid.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace pdlab::detail {

struct BucketGrid {
  double x0 = 0, y0 = 0, cs = 1;
  long ncx = 1, ncy = 1;
  std::vector<uint32_t> start, order;  // cell c holds order[start[c] .. start[c + 1])
  std::vector<long> cell_of;

  BucketGrid(const std::vector<double>& x, const std::vector<double>& y, double min_cell) {
    const size_t n = x.size();
    cell_of.assign(n, 0);
    order.assign(n, 0);
    if (n == 0) {
      start.assign(2, 0);
      return;
    }
    x0 = *std::min_element(x.begin(), x.end()), y0 = *std::min_element(y.begin(), y.end());
    const double x1 = *std::max_element(x.begin(), x.end()), y1 = *std::max_element(y.begin(), y.end());
    const double extent = std::max(x1 - x0, y1 - y0);
    cs = std::max(min_cell, extent / std::ceil(2 * std::sqrt(static_cast<double>(n)) + 1));
    if (!(cs > 0)) cs = 1;
    ncx = std::max(1L, static_cast<long>((x1 - x0) / cs) + 1);
    ncy = std::max(1L, static_cast<long>((y1 - y0) / cs) + 1);
    start.assign(static_cast<size_t>(ncx * ncy) + 1, 0);
    for (size_t i = 0; i < n; ++i) {
      const long cx = std::min(ncx - 1, static_cast<long>((x[i] - x0) / cs));
      const long cy = std::min(ncy - 1, static_cast<long>((y[i] - y0) / cs));
      cell_of[i] = cy * ncx + cx;
      ++start[static_cast<size_t>(cell_of[i]) + 1];
    }
    for (size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (size_t i = 0; i < n; ++i) order[fill[static_cast<size_t>(cell_of[i])]++] = static_cast<uint32_t>(i);
  }

  // The cell of coordinate v along an axis from v0 with n cells, clamped to the grid.
  long cell(double v, double v0, long n) const {
    return static_cast<long>(std::clamp(std::floor((v - v0) / cs), 0.0, static_cast<double>(n - 1)));
  }

  // The point of (x, y), the coordinates the grid was built over, nearest the place (qx, qy),
  // the point `skip` left out (SIZE_MAX: none), the lowest index of equals; SIZE_MAX where none is
  // left. d2 gets its squared distance.
  size_t nearest(const std::vector<double>& x, const std::vector<double>& y, double qx, double qy, size_t skip,
                 double& d2) const {
    const long cx = cell(qx, x0, ncx), cy = cell(qy, y0, ncy);
    // How far a place off the grid lies outside it: rings are counted from its nearest cell.
    const double ox = std::max({x0 - qx, qx - (x0 + static_cast<double>(ncx) * cs), 0.0});
    const double oy = std::max({y0 - qy, qy - (y0 + static_cast<double>(ncy) * cs), 0.0});
    d2 = std::numeric_limits<double>::infinity();
    size_t best = SIZE_MAX;
    for (long r = 0; r <= std::max(ncx, ncy); ++r) {
      ring(cx, cy, r, [&](uint32_t j) {
        if (j == skip) return;
        const double ex = x[j] - qx, ey = y[j] - qy, e2 = ex * ex + ey * ey;
        if (e2 < d2 || (e2 == d2 && j < best)) d2 = e2, best = j;
      });
      const double reach = static_cast<double>(r) * cs - std::hypot(ox, oy);  // no point beyond ring r is closer
      if (reach > 0 && d2 < reach * reach) break;
    }
    return best;
  }

  // Calls f(j) for every point in the cells at Chebyshev ring distance `ring` from cell (cx, cy).
  template <class F>
  void ring(long cx, long cy, long ring, F&& f) const {
    for (long uy = cy - ring; uy <= cy + ring; ++uy) {
      if (uy < 0 || uy >= ncy) continue;
      const bool edge_row = uy == cy - ring || uy == cy + ring;
      for (long ux = cx - ring; ux <= cx + ring; ux += edge_row || ring == 0 ? 1 : 2 * ring) {
        if (ux < 0 || ux >= ncx) continue;
        const size_t c = static_cast<size_t>(uy * ncx + ux);
        for (uint32_t k = start[c]; k < start[c + 1]; ++k) f(order[k]);
      }
    }
  }
};

}  // namespace pdlab::detail
