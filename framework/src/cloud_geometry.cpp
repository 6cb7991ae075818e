// Neighbours, covered places and boundary points of a point set on no lattice (cloud_geometry.hpp).
#include "pdlab/cloud_geometry.hpp"

#include <numbers>

namespace pdlab {

double PointIndex::largest_spacing(const Points& P) {
  double h = 0;
  for (size_t k = 0; k < P.n; ++k) h = std::max(h, P.spacing(k));
  return h;
}

// Cells of at least the largest near distance (at most about 4 per point: bucket_grid.hpp).
PointIndex::PointIndex(const Points& P) : P_(&P), hmax_(largest_spacing(P)), grid_(P.x, P.y, kNearFactor * hmax_) {}

bool PointIndex::covers(double x, double y) const {
  bool in = false;
  within(x, y, hmax_, [&](size_t k) { in = in || std::hypot(P_->x[k] - x, P_->y[k] - y) <= P_->spacing(k); });
  return in;
}

NearPoints near_points(const Points& P, const PointIndex& index) {
  NearPoints N;
  N.offset.assign(P.n + 1, 0);
  std::vector<uint32_t> row;
  for (size_t i = 0; i < P.n; ++i) {
    row.clear();
    const double hi = P.spacing(i);
    index.within(P.x[i], P.y[i], 0.5 * kNearFactor * (hi + index.max_spacing()), [&](size_t j) {
      if (j != i && std::hypot(P.x[j] - P.x[i], P.y[j] - P.y[i]) <= 0.5 * kNearFactor * (hi + P.spacing(j)))
        row.push_back(static_cast<uint32_t>(j));
    });
    std::sort(row.begin(), row.end());
    N.nbr.insert(N.nbr.end(), row.begin(), row.end());
    N.offset[i + 1] = static_cast<uint32_t>(N.nbr.size());
  }
  return N;
}

NearPoints near_points(const Points& P) { return near_points(P, PointIndex(P)); }

std::vector<uint8_t> boundary_flags(const Points& P, const NearPoints& near) {
  std::vector<uint8_t> out(P.n, 0);
  std::vector<double> angle;
  for (size_t i = 0; i < P.n; ++i) {
    angle.clear();
    near.each(i, [&](size_t j) { angle.push_back(std::atan2(P.y[j] - P.y[i], P.x[j] - P.x[i])); });
    if (angle.size() < 2) {
      out[i] = 1;
      continue;
    }
    std::sort(angle.begin(), angle.end());
    double gap = angle.front() + 2 * std::numbers::pi - angle.back();  // across the cut at -pi
    for (size_t k = 1; k < angle.size(); ++k) gap = std::max(gap, angle[k] - angle[k - 1]);
    out[i] = gap > kBoundaryGap;
  }
  return out;
}

bool on_cloud_edge(const Points& P, const PointIndex& index, double x, double y) {
  if (P.n == 0 || !std::isfinite(x) || !std::isfinite(y)) return true;
  // h: the spacing of the point nearest e (the nearest within the largest spacing, else any).
  double best = INFINITY, h = index.max_spacing();
  index.within(x, y, 2 * index.max_spacing(), [&](size_t k) {
    const double d = std::hypot(P.x[k] - x, P.y[k] - y);
    if (d < best) best = d, h = P.spacing(k);
  });
  if (!index.covers(x, y)) return true;
  for (int a = 0; a < 16; ++a) {
    const double t = a * std::numbers::pi / 8;
    if (!index.covers(x + h * std::cos(t), y + h * std::sin(t))) return true;
  }
  return false;
}

}  // namespace pdlab
