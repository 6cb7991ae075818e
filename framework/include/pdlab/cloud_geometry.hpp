// What the lattice's users ask of rows and columns, answered for a point set on no lattice
// (Points::on_lattice == false: a mesh's centroids, a point file) from the positions and the
// per-point spacings h_k alone (docs/model.md, "Neighbours, edges and boundary points off the
// lattice"): which points are near each other (the 8-neighbourhood's counterpart), which places
// the points cover (a lattice cell that holds a point), and which points lie on the boundary.
// Set-up and sampling code only (crack tracking, shapes, probes, loads): nothing in a step loop.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "pdlab/bucket_grid.hpp"
#include "pdlab/model.hpp"

namespace pdlab {

// Points i and j are near each other where |x_i - x_j| <= kNearFactor (h_i + h_j) / 2. On a square
// grid (h = dx) that is the 8-neighbourhood (sqrt(2) dx <= 1.75 dx < 2 dx), with room for points
// jittered by up to a tenth of a spacing; on triangles it reaches the centroids of the triangles
// sharing an edge or a corner (up to 1.52 h apart on equilateral ones).
inline constexpr double kNearFactor = 1.75;
// A point is a boundary point where its near points leave an empty wedge (a largest angle between
// consecutive directions to them) wider than this [rad]: 3 pi / 4, between the 180 degrees a
// point on a straight edge leaves and the 45 (grid) to 90 (irregular triangles) inside a body.
inline constexpr double kBoundaryGap = 0.75 * 3.14159265358979323846;

// A bucket grid over the points (bucket_grid.hpp, cells of at least the largest near distance),
// for searches within a radius.
class PointIndex {
public:
  explicit PointIndex(const Points& P);
  // Calls f(k) for every point k within r of (x, y).
  template <class F>
  void within(double x, double y, double r, F&& f) const {
    if (P_->n == 0 || !std::isfinite(x) || !std::isfinite(y) || !(r >= 0)) return;
    const detail::BucketGrid& g = grid_;
    const long c0 = g.cell(x - r, g.x0, g.ncx), c1 = g.cell(x + r, g.x0, g.ncx);
    const long r0 = g.cell(y - r, g.y0, g.ncy), r1 = g.cell(y + r, g.y0, g.ncy);
    for (long b = r0; b <= r1; ++b)
      for (long a = c0; a <= c1; ++a) {
        const size_t c = static_cast<size_t>(b * g.ncx + a);
        for (uint32_t q = g.start[c]; q < g.start[c + 1]; ++q) {
          const uint32_t k = g.order[q];
          if (std::hypot(P_->x[k] - x, P_->y[k] - y) <= r) f(k);
        }
      }
  }
  // Whether (x, y) lies within some point k's spacing h_k of it: inside the body, to within the
  // resolution of its points (on a square grid, within half a spacing of the grid's cells).
  bool covers(double x, double y) const;
  double max_spacing() const { return hmax_; }

private:
  static double largest_spacing(const Points& P);
  const Points* P_;
  double hmax_ = 0;
  detail::BucketGrid grid_;
};

// The near points of every point (kNearFactor), in CSR form, each row sorted: j is in i's row
// exactly when i is in j's.
struct NearPoints {
  std::vector<uint32_t> offset, nbr;
  template <class F>
  void each(size_t i, F&& f) const {
    for (uint32_t k = offset[i]; k < offset[i + 1]; ++k) f(static_cast<size_t>(nbr[k]));
  }
};
NearPoints near_points(const Points& P, const PointIndex& index);
NearPoints near_points(const Points& P);

// Per point: 1 where its near points leave an empty wedge wider than kBoundaryGap around it
// (a point with fewer than two near points is one too).
std::vector<uint8_t> boundary_flags(const Points& P, const NearPoints& near);

// Whether the place e lies on the body's edge: some place within h of e (e itself and 16
// places on the circle of radius h around it) is not covered (PointIndex::covers), h the spacing
// of the point nearest e. On a square grid: e within 0.5 to 0.63 spacings of the body's outer
// cells' edge (0.5 in line with a point, 0.63 midway between two).
bool on_cloud_edge(const Points& P, const PointIndex& index, double x, double y);

}  // namespace pdlab
