// Bond families of point clouds (points not on one lattice): bucket-grid search, the symmetric
// partial-volume rule over the pair's mean cell side, BondFamily's CSR layout, and the Hilbert
// order a decomposition cuts into contiguous ranges (docs/model.md, "Points not on one lattice").
#include "pdlab/cloud_neighbors.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "pdlab/bucket_grid.hpp"

namespace pdlab {

double cloud_partial_volume(double r, double d, double hi, double hj, bool enabled) {
  return partial_volume_factor(r, d, 0.5 * (hi + hj), enabled);
}

double cloud_search_radius(const std::vector<double>& h, double horizon, bool partial_volume) {
  const double hmax = h.empty() ? 0.0 : *std::max_element(h.begin(), h.end());
  // Every pair with a non-zero factor lies within d + (h_i + h_j) / 2 <= d + hmax.
  return search_radius(horizon, partial_volume ? 2 * hmax : 0, partial_volume) * (1 + 1e-10);
}

Families cloud_families(const PointCloud& c, double horizon, bool partial_volume) {
  std::vector<double> h(c.size());
  for (size_t i = 0; i < c.size(); ++i) h[i] = std::sqrt(c.area[i]);
  return cloud_families(c.x, c.y, h, horizon, partial_volume);
}

Families cloud_families(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& h,
                        double horizon, bool partial_volume) {
  const size_t n = x.size();
  Families f;
  f.offset.assign(n + 1, 0);
  if (n == 0) return f;
  const double radius = cloud_search_radius(h, horizon, partial_volume);
  const detail::BucketGrid g(x, y, radius);
  const double r2 = radius * radius;
  std::vector<uint32_t> row;
  for (size_t i = 0; i < n; ++i) {
    row.clear();
    const long cx = g.cell_of[i] % g.ncx, cy = g.cell_of[i] / g.ncx;
    for (long ring = 0; ring <= 1; ++ring)
      g.ring(cx, cy, ring, [&](uint32_t j) {
        if (j == i) return;
        const double ex = x[j] - x[i], ey = y[j] - y[i];
        if (ex * ex + ey * ey > r2) return;
        if (cloud_partial_volume(std::hypot(ex, ey), horizon, h[i], h[j], partial_volume) > 0) row.push_back(j);
      });
    std::sort(row.begin(), row.end());
    f.nbr.insert(f.nbr.end(), row.begin(), row.end());
    f.offset[i + 1] = static_cast<uint32_t>(f.nbr.size());
  }
  return f;
}

BondFamily cloud_bond_family(const PointCloud& c, double horizon, double thickness, bool partial_volume) {
  const size_t n = c.size();
  Families fam = cloud_families(c, horizon, partial_volume);
  BondFamily B;
  B.offset = std::move(fam.offset);
  B.nbr = std::move(fam.nbr);
  const size_t nb = B.nbr.size();
  B.len.resize(nb), B.beta.resize(nb), B.wv.resize(nb), B.twin.resize(nb);
  for (size_t i = 0; i < n; ++i) {
    const double hi = std::sqrt(c.area[i]);
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      const uint32_t j = B.nbr[k];
      const double r = std::hypot(c.x[j] - c.x[i], c.y[j] - c.y[i]);
      B.len[k] = r;
      B.beta[k] = cloud_partial_volume(r, horizon, hi, std::sqrt(c.area[j]), partial_volume);
      B.wv[k] = B.beta[k] * (c.area[j] * thickness);
      auto first = B.nbr.begin() + B.offset[j], last = B.nbr.begin() + B.offset[j + 1];
      auto it = std::lower_bound(first, last, static_cast<uint32_t>(i));
      B.twin[k] = it != last && *it == i ? static_cast<uint32_t>(it - B.nbr.begin()) : BondFamily::kNoTwin;
    }
  }
  B.broken.assign(nb, 0);
  B.breakable.assign(nb, 1);
  B.row_broke.assign(n, 0);
  return B;
}

// The classic rotate-and-flip walk (Warren, Hacker's Delight, 2nd ed. 2013, ch. 16).
uint64_t hilbert_index(uint32_t x, uint32_t y, int bits) {
  const uint32_t n = 1u << bits;
  uint64_t d = 0;
  for (uint32_t s = 1u << (bits - 1); s > 0; s >>= 1) {
    const uint32_t rx = (x & s) ? 1 : 0, ry = (y & s) ? 1 : 0;
    d += static_cast<uint64_t>(s) * s * ((3 * rx) ^ ry);
    if (ry == 0) {
      if (rx == 1) x = n - 1 - x, y = n - 1 - y;  // only the bits below s matter from here on
      std::swap(x, y);
    }
  }
  return d;
}

std::vector<uint32_t> hilbert_order(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  if (n < 2) return order;
  constexpr int kBits = 20;
  const double x0 = *std::min_element(x.begin(), x.end()), y0 = *std::min_element(y.begin(), y.end());
  const double side = std::max(*std::max_element(x.begin(), x.end()) - x0, *std::max_element(y.begin(), y.end()) - y0);
  const double cells = static_cast<double>(1u << kBits);
  const auto q = [&](double v, double v0) {
    const double t = side > 0 ? (v - v0) / side * cells : 0;
    return static_cast<uint32_t>(std::clamp(t, 0.0, cells - 1));
  };
  std::vector<uint64_t> key(n);
  for (size_t i = 0; i < n; ++i) key[i] = hilbert_index(q(x[i], x0), q(y[i], y0), kBits);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    if (key[a] != key[b]) return key[a] < key[b];
    if (x[a] != x[b]) return x[a] < x[b];
    return y[a] < y[b];
  });
  return order;
}

PointCloud permuted(const PointCloud& c, const std::vector<uint32_t>& order) {
  const size_t n = order.size();
  PointCloud p;
  p.region_names = c.region_names;
  const auto take = [&](const std::vector<double>& from, std::vector<double>& to) {
    if (from.empty()) return;
    to.resize(n);
    for (size_t k = 0; k < n; ++k) to[k] = from[order[k]];
  };
  take(c.x, p.x), take(c.y, p.y), take(c.area, p.area), take(c.E, p.E), take(c.rho, p.rho), take(c.G0, p.G0);
  if (!c.region.empty()) {
    p.region.resize(n);
    for (size_t k = 0; k < n; ++k) p.region[k] = c.region[order[k]];
  }
  std::vector<uint32_t> where(n);
  for (size_t k = 0; k < n; ++k) where[order[k]] = static_cast<uint32_t>(k);
  for (const PointSet& s : c.sets) {
    PointSet t{s.name, s.dim, {}, s.length};
    t.points.reserve(s.points.size());
    for (uint32_t i : s.points) t.points.push_back(where[i]);
    std::sort(t.points.begin(), t.points.end());
    p.sets.push_back(std::move(t));
  }
  return p;
}

}  // namespace pdlab
