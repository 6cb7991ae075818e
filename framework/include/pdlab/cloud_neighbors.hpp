// Bond families for points that are not on one lattice (a PointCloud): a bucket-grid neighbour
// search, the partial-volume rule for unequal cells, the bond family in BondFamily's CSR layout,
// and a rank-independent point order along a Hilbert curve (docs/model.md, "Points not on one
// lattice").
#pragma once
#include <cstdint>
#include <vector>

#include "pdlab/model.hpp"
#include "pdlab/neighbors.hpp"
#include "pdlab/point_source.hpp"

namespace pdlab {

// The partial-volume factor of the bond between points of equivalent cell sides h_i and h_j
// (h = sqrt(area)) at distance r, horizon d: the lattice's linear ramp (neighbors.hpp) over the
// pair's mean side h = (h_i + h_j) / 2, so beta_ij = beta_ji and, on a lattice, beta = the
// lattice's factor. With the correction off: 1 up to d, 0 beyond.
double cloud_partial_volume(double r, double d, double hi, double hj, bool enabled);

// The radius that holds every pair with a non-zero factor, d + max h (with the correction) or d,
// for points of sides h.
double cloud_search_radius(const std::vector<double>& h, double horizon, bool partial_volume);

// Every pair (i, j != i) with a non-zero factor: within d + (h_i + h_j) / 2 with the correction,
// within d without. Rows sorted by j; j is in i's row exactly when i is in j's. Of points at
// (x, y) with sides h, or of the cloud (h = sqrt(area)).
Families cloud_families(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& h,
                        double horizon, bool partial_volume);
Families cloud_families(const PointCloud& c, double horizon, bool partial_volume);

// The bond family of the cloud: nbr, len, beta, wv = beta * area_j * thickness, twin, broken = 0,
// breakable = 1, row_broke = 0.
BondFamily cloud_bond_family(const PointCloud& c, double horizon, double thickness, bool partial_volume);

// The index of cell (x, y) along the Hilbert curve of a 2^bits x 2^bits grid (bits in 1..31).
uint64_t hilbert_index(uint32_t x, uint32_t y, int bits);

// The permutation (order[k] = the input index of the k-th point) along a Hilbert curve over the
// cloud's bounding box (2^20 x 2^20 cells), ties broken by (x, y): it depends on the coordinates
// only, not on the input order, so contiguous ranges of it are the same on any rank count.
std::vector<uint32_t> hilbert_order(const std::vector<double>& x, const std::vector<double>& y);

// The cloud renumbered: point k of the result is point order[k] of c (sets and regions follow).
PointCloud permuted(const PointCloud& c, const std::vector<uint32_t>& order);

}  // namespace pdlab
