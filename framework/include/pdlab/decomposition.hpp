// Domain decomposition of the points over MPI ranks (docs/scaling.md), of two kinds.
//
// Strips (a body on a lattice): whole grid rows (y = const). Points are numbered row by row
// (model.hpp: i = row * nx + column), so a strip is one contiguous range of point indices, and so
// are its ghost rows. A rank holds the rows [held_row0, held_row1): its own rows and, each side,
// the rows within the bond search radius (the horizon plus the partial-volume shell), which other
// ranks own. Its points are numbered as the whole plate's, less the first held one.
// A body that is not the full grid (shapes.hpp) is numbered row by row too, so a strip of its
// lattice rows is again one contiguous range of points: `row_first` says where each row starts,
// and its strips are balanced by the bonds of their points (balanced_rows).
//
// Curve ranges (points not on a lattice, numbered along a Hilbert curve: cloud_neighbors.hpp):
// rank r owns one contiguous range of the global numbering, balanced by bond count. It holds its
// ghosts (the other ranks' points within the search radius of its owned points) with lower
// global index, ascending, then its owned range, then its ghosts with higher index, ascending
// (held_global). Ghosts from one peer are one contiguous run of local points (the peer's range
// is contiguous and the local order is the global order); what a rank sends one peer may be
// several runs of its owned range, which exchange_ghosts packs into one message.
//
// In both kinds the local order is the global order: every owned point's family holds the same
// neighbours in the same order, and each pair's lower end is the same point, with the same
// geometry, as on one process, which makes each owned point's force sum bit for bit the
// one-process sum (the row templates and work units of the mixed-precision loops,
// bond_kernels.hpp, depend on index offsets, which ghost runs change: common.cpp builds work
// units of grouped rows only on a lattice, where strips keep those offsets). Ghost points carry
// no bonds of their own; their displacements come from their owners before every evaluation
// (System::exchange_halo).
//
// Where the whole plate's anchor point (model.hpp, Points::anchor) is not among the held points,
// it is appended as one more ghost point, whose displacement is broadcast by its owner.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "pdlab/model.hpp"

namespace pdlab {

struct Decomposition {
  int rank = 0, ranks = 1;
  int nx = 0, ny = 0;
  int halo_rows = 0;               // strips: ghost rows each side (within the search radius); ranges: 0
  double radius = 0;               // ranges: ghosts lie within this distance of an owned point [m]
  // Strips: ny + 1, the global index of each row's first point (j nx on the full grid). Ranges:
  // ranks + 1, rank r owning the points [row_first[r], row_first[r + 1]). Either way the last
  // entry is the whole plate's point count.
  std::vector<size_t> row_first;
  std::vector<int> row_start;      // ranks + 1: rank r owns rows [row_start[r], row_start[r + 1]) (ranges: r)
  int held_row0 = 0, held_row1 = 0;
  // Strips: the global index of local point 0. Both kinds: first + owned_begin is the global
  // index of the first owned point (the owned points are one run of both numberings).
  size_t first = 0;
  size_t held = 0;                 // local points held (owned and ghosts); the appended anchor is point `held`
  size_t owned_begin = 0, owned_end = 0;  // local indices of the owned points
  // Ranges: the global index of each held point (held entries, ascending); empty for strips,
  // whose held points are [first, first + held).
  std::vector<size_t> held_global;
  size_t anchor_global = 0;
  int anchor_owner = 0;
  size_t anchor_local = 0;
  bool anchor_appended = false;
  // One contiguous run of local points sent to, or received from, one peer. receives: at most
  // one per peer. sends: strips one per peer; ranges one or more per peer, next to each other in
  // the list, whose concatenation (in list order) is that peer's receive from this rank.
  struct Slice {
    int peer = 0;
    size_t begin = 0, count = 0;
  };
  std::vector<Slice> sends, receives;

  bool ranges() const { return !held_global.empty(); }  // curve ranges, not strips

  size_t points() const { return held + (anchor_appended ? 1 : 0); }  // local points
  size_t owned() const { return owned_end - owned_begin; }
  bool owns(size_t local) const { return local >= owned_begin && local < owned_end; }
  size_t owned_by(int r) const {
    return row_first[static_cast<size_t>(row_start[static_cast<size_t>(r) + 1])] -
           row_first[static_cast<size_t>(row_start[static_cast<size_t>(r)])];
  }
  size_t global_of(size_t local) const {
    if (local >= held) return anchor_global;
    return held_global.empty() ? first + local : held_global[local];
  }
  // The local index of a held point of the plate (the appended anchor excluded); nullopt if not held.
  std::optional<size_t> held_local(size_t global) const {
    if (!held_global.empty()) {
      const auto it = std::lower_bound(held_global.begin(), held_global.end(), global);
      if (it == held_global.end() || *it != global) return std::nullopt;
      return static_cast<size_t>(it - held_global.begin());
    }
    if (global < first || global >= first + held) return std::nullopt;
    return global - first;
  }
  // Displacement bytes one rank receives per exchange (its ghosts; the anchor's broadcast aside).
  size_t halo_bytes() const {
    size_t n = 0;
    for (const Slice& s : receives) n += s.count;
    return 2 * sizeof(double) * n;
  }
};

// Rank `rank` of `ranks` strips over the nx x ny grid: rank r owns rows [r ny / ranks,
// (r + 1) ny / ranks); halo_rows ghost rows each side; the anchor is the whole plate's point
// nearest its centroid (anchor_point). Needs ny >= ranks.
Decomposition make_strips(int nx, int ny, int halo_rows, int rank, int ranks, size_t anchor_global);
// The same over rows starting at row_first (ny + 1 entries) with rank r owning the rows
// [row_start[r], row_start[r + 1]) (ranks + 1 entries, increasing).
Decomposition make_strips(const std::vector<size_t>& row_first, const std::vector<int>& row_start, int nx, int halo_rows,
                          int rank, int ranks, size_t anchor_global);
// The rows a body's points lie in, balanced by `weight` (one number per point, its bonds): rank r
// starts at the first row where the weight before it reaches r / ranks of the whole, each rank
// at least one row. Needs ny >= ranks.
std::vector<int> balanced_rows(const std::vector<size_t>& row_first, const std::vector<double>& weight, int ranks);

// Rank `rank` of `ranks` over points not on a lattice, numbered along a space-filling curve
// (whole.on_lattice false; any order works, the curve's keeps ghosts few): rank r owns the
// points [s_r, s_(r + 1)), s_r the first index where the weight of the points before it,
// bonds_per_point summed in index order, reaches r / ranks of the whole (each rank at least one
// point, so a rank's weight is within the largest point weight of the mean); its ghosts are the
// other ranks' points within search_radius (inclusive) of one of its owned points; the anchor is
// anchor_point(whole). Throws std::invalid_argument where there are fewer points than ranks or
// the weights are not one finite, non-negative number per point.
Decomposition make_cloud_ranges(const Points& whole, const std::vector<double>& bonds_per_point, double search_radius,
                                int rank, int ranks);

// Of points not on a lattice (spacing h per point, Points::spacing): the radius that holds every
// neighbour with a non-zero partial-volume factor (cloud_neighbors.hpp), as cloud_families
// searches, and each point's bond count under that rule (the weights make_cloud_ranges balances).
double cloud_search_radius(const Points& P, double horizon, bool partial_volume);
std::vector<double> cloud_bonds_per_point(const Points& P, double horizon, bool partial_volume);

// The point nearest the centroid of P's points (the first of equals), as bond_based finds it.
size_t anchor_point(const Points& P);

// The held points of the plate `grid` (in local order, then the anchor if appended),
// with their coordinates and material, and Points::anchor set.
Points held_points(const Points& grid, const Decomposition& d);

// The ghosts' values of a per-point array of the held points (data[comps i + c]) from their
// owners, all ranks at once (comm::exchange over d's sends and receives: one message per peer
// and direction; several send runs to one peer are packed into one buffer first).
void exchange_ghosts(const Decomposition& d, double* data, size_t comps);

}  // namespace pdlab
