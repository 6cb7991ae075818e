// Domain decomposition of the point grid over MPI ranks (docs/scaling.md): strips of whole grid
// rows (y = const). Points are numbered row by row (model.hpp: i = row * nx + column), so a strip
// is one contiguous range of point indices, and so are its ghost rows. A rank holds the rows
// [held_row0, held_row1): its own rows and, each side, the rows within the bond search radius
// (the horizon plus the partial-volume shell), which other ranks own. Its points are numbered
// as the whole plate's, less the first held one: every owned point's family holds the same
// neighbours in the same order, at the same index offsets, with the same geometry, and so the
// same row templates and work units of the mixed-precision loops (bond_kernels.hpp) as on one
// process, which makes each owned point's force sum bit for bit the one-process sum. Ghost
// points carry no bonds of their own; their displacements come from their owners before every
// evaluation (System::exchange_halo), by contiguous slices of the state, no packing.
//
// A body that is not the full grid (shapes.hpp) is numbered row by row too, so a strip of its
// lattice rows is again one contiguous range of points: `row_first` says where each row starts,
// and its strips are balanced by the bonds of their points (make_body_strips).
//
// Where the whole plate's anchor point (model.hpp, Points::anchor) is not among the held rows,
// it is appended as one more ghost point, whose displacement is broadcast by its owner.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "pdlab/model.hpp"

namespace pdlab {

struct Decomposition {
  int rank = 0, ranks = 1;
  int nx = 0, ny = 0;
  int halo_rows = 0;               // ghost rows each side (within the search radius)
  std::vector<size_t> row_first;   // ny + 1: the global index of each row's first point (j nx on the full grid)
  std::vector<int> row_start;      // ranks + 1: rank r owns grid rows [row_start[r], row_start[r + 1])
  int held_row0 = 0, held_row1 = 0;
  size_t first = 0;                // global index of local point 0
  size_t held = 0;                 // local points of the held rows; the appended anchor is point `held`
  size_t owned_begin = 0, owned_end = 0;  // local indices of the owned points
  size_t anchor_global = 0;
  int anchor_owner = 0;
  size_t anchor_local = 0;
  bool anchor_appended = false;
  // One contiguous run of local points sent to, or received from, one peer.
  struct Slice {
    int peer = 0;
    size_t begin = 0, count = 0;
  };
  std::vector<Slice> sends, receives;

  size_t points() const { return held + (anchor_appended ? 1 : 0); }  // local points
  size_t owned() const { return owned_end - owned_begin; }
  bool owns(size_t local) const { return local >= owned_begin && local < owned_end; }
  size_t owned_by(int r) const {
    return row_first[static_cast<size_t>(row_start[static_cast<size_t>(r) + 1])] -
           row_first[static_cast<size_t>(row_start[static_cast<size_t>(r)])];
  }
  size_t global_of(size_t local) const { return local < held ? first + local : anchor_global; }
  // The local index of a held point of the plate (the appended anchor excluded); nullopt if not held.
  std::optional<size_t> held_local(size_t global) const {
    if (global < first || global >= first + held) return std::nullopt;
    return global - first;
  }
  // Displacement bytes one rank receives per exchange (its ghost rows; the anchor's broadcast aside).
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

// The point nearest the centroid of P's points (the first of equals), as bond_based finds it.
size_t anchor_point(const Points& P);

// The held points of the plate `grid` (rows [held_row0, held_row1), then the anchor if appended),
// with their coordinates and material, and Points::anchor set.
Points held_points(const Points& grid, const Decomposition& d);

// The ghosts' values of a per-point array of the held points (data[comps i + c]) from their
// owners, all ranks at once (comm::exchange over d's sends and receives).
void exchange_ghosts(const Decomposition& d, double* data, size_t comps);

}  // namespace pdlab
