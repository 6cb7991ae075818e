// Cell-list neighbour search and the geometric helpers of the bond family.
#include "pdlab/neighbors.hpp"

#include <algorithm>
#include <cmath>

namespace pdlab {

Families cell_list_families(const std::vector<double>& x, const std::vector<double>& y, double radius) {
  const size_t n = x.size();
  Families f;
  f.offset.assign(n + 1, 0);
  if (n == 0) return f;
  const double x0 = *std::min_element(x.begin(), x.end()), y0 = *std::min_element(y.begin(), y.end());
  const double x1 = *std::max_element(x.begin(), x.end()), y1 = *std::max_element(y.begin(), y.end());
  const double cs = radius;
  const long ncx = std::max(1L, static_cast<long>((x1 - x0) / cs) + 1);
  const long ncy = std::max(1L, static_cast<long>((y1 - y0) / cs) + 1);
  // Counting sort of points into cells.
  std::vector<uint32_t> cell_start(static_cast<size_t>(ncx * ncy) + 1, 0), order(n);
  std::vector<long> cell_of(n);
  for (size_t i = 0; i < n; ++i) {
    const long cx = std::min(ncx - 1, static_cast<long>((x[i] - x0) / cs));
    const long cy = std::min(ncy - 1, static_cast<long>((y[i] - y0) / cs));
    cell_of[i] = cy * ncx + cx;
    ++cell_start[static_cast<size_t>(cell_of[i]) + 1];
  }
  for (size_t c = 1; c < cell_start.size(); ++c) cell_start[c] += cell_start[c - 1];
  {
    std::vector<uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (size_t i = 0; i < n; ++i) order[fill[static_cast<size_t>(cell_of[i])]++] = static_cast<uint32_t>(i);
  }
  const double r2 = radius * radius;
  std::vector<uint32_t> row;
  for (size_t i = 0; i < n; ++i) {
    row.clear();
    const long cx = cell_of[i] % ncx, cy = cell_of[i] / ncx;
    for (long dy = -1; dy <= 1; ++dy)
      for (long dxc = -1; dxc <= 1; ++dxc) {
        const long ux = cx + dxc, uy = cy + dy;
        if (ux < 0 || uy < 0 || ux >= ncx || uy >= ncy) continue;
        const size_t c = static_cast<size_t>(uy * ncx + ux);
        for (uint32_t k = cell_start[c]; k < cell_start[c + 1]; ++k) {
          const uint32_t j = order[k];
          if (j == i) continue;
          const double ex = x[j] - x[i], ey = y[j] - y[i];
          if (ex * ex + ey * ey <= r2) row.push_back(j);
        }
      }
    std::sort(row.begin(), row.end());
    f.nbr.insert(f.nbr.end(), row.begin(), row.end());
    f.offset[i + 1] = static_cast<uint32_t>(f.nbr.size());
  }
  return f;
}

Families brute_force_families(const std::vector<double>& x, const std::vector<double>& y, double radius) {
  const size_t n = x.size();
  Families f;
  f.offset.assign(n + 1, 0);
  const double r2 = radius * radius;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double ex = x[j] - x[i], ey = y[j] - y[i];
      if (ex * ex + ey * ey <= r2) f.nbr.push_back(static_cast<uint32_t>(j));
    }
    f.offset[i + 1] = static_cast<uint32_t>(f.nbr.size());
  }
  return f;
}

double partial_volume_factor(double r, double d, double dx, bool enabled) {
  const double eps = 1e-10 * dx;
  if (!enabled) return r <= d + eps ? 1.0 : 0.0;
  if (r <= d - 0.5 * dx + eps) return 1.0;
  if (r >= d + 0.5 * dx - eps) return 0.0;
  return (d + 0.5 * dx - r) / dx;
}

double search_radius(double d, double dx, bool partial_volume) {
  return (partial_volume ? d + 0.5 * dx : d) * (1 + 1e-10);
}

static double orient(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

bool segments_cross(double px, double py, double qx, double qy, double ax, double ay, double bx, double by) {
  const double o1 = orient(px, py, qx, qy, ax, ay), o2 = orient(px, py, qx, qy, bx, by);
  const double o3 = orient(ax, ay, bx, by, px, py), o4 = orient(ax, ay, bx, by, qx, qy);
  // Bond endpoints (a, b) on opposite sides of the crack line, and the crack's ends on opposite
  // sides of (or on) the bond line. The sides are half-open: a point exactly on the crack line
  // counts as the negative side, so a crack through a row of points cuts that row from its
  // positive neighbours (the row is not left fully bonded, as a strict test would leave it), and
  // the classification is per point, the same for a bond and its twin.
  const bool a_pos = o1 > 0, b_pos = o2 > 0;
  return a_pos != b_pos && o3 * o4 <= 0;
}

}  // namespace pdlab
