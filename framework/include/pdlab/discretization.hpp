// The discretised body as System holds it, fixed once set up: per point its reference position,
// volume, material, region, local spacing and horizon; the bond families' geometry; and the
// lattice the points lie on, where they lie on one. Built by System's constructor (system.cpp),
// read-only afterwards: models, loads, observers and tools see it through const accessors.
//
// The per-point arrays are stored per point even where today's set-up gives every point the same
// spacing (dx) and horizon (delta), so that point sets of varying resolution and point sets on no
// lattice (a mesh, a file of points with their areas) can be described by the same type: for
// those lattice() is empty, and nothing outside the lattice's own users (cracks.hpp's tip search,
// the summary's grid block, the field writer's grid) assumes rows and columns.
//
// Under MPI (decomposition.hpp) a Discretization is one rank's part: points() and every per-point
// array are the held points' (owned, then ghosts, then the anchor), whole() is the whole body's
// points (every rank holds them), and lattice() describes the whole body's lattice.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "pdlab/decomposition.hpp"
#include "pdlab/model.hpp"

namespace pdlab {

// A range [begin, end) of point indices.
struct PointRange {
  size_t begin = 0, end = 0;
  size_t size() const { return end - begin; }
  bool contains(size_t i) const { return i >= begin && i < end; }
};

// The lattice of square cells a point set lies on (model.hpp's grid rule): nx x ny cells of
// dx x dx from the corner (x0, y0), one point at the centre of each cell the body holds. `full`
// where every cell holds one (point j nx + i is cell (i, j)); else Points::lattice and
// Points::cell of whole() map cells to points and back.
struct Lattice {
  int nx = 0, ny = 0;
  double dx = 0, x0 = 0, y0 = 0;
  bool full = true;
  double length() const { return nx * dx; }  // extent in x it covers [m]
  double width() const { return ny * dx; }   // extent in y [m]
};

class Discretization {
public:
  // The held points: positions x, y [m], volumes [m^3], and the material per point (rho, E, G0),
  // the plain arrays a right-hand side and the loads read. Their nx, ny, dx, x0, y0 are the whole
  // body's lattice's (lattice()).
  const Points& points() const { return points_; }
  size_t n() const { return points_.n; }
  // Per held point: the [[material.region]] whose law gives its material (its index in
  // [material] regions, the last one holding it), -1 where the body's own law does.
  const std::vector<int32_t>& region() const { return region_; }
  // Per held point: its local spacing (the lattice spacing dx today) [m] and horizon [m].
  const std::vector<double>& spacing() const { return spacing_; }
  const std::vector<double>& horizon() const { return horizon_; }
  // The horizon the families were searched with: every point's, as long as it is uniform [m].
  double uniform_horizon() const { return delta_; }
  // The held points' bond families (model.hpp): their geometry (offset, nbr, twin, len, beta, wv)
  // and breakable flags are fixed here; the broken and row_broke flags stored alongside them for
  // the models' loops are the state's (System::state(), State::broken()) and change only through
  // System's passes and restore.
  const BondFamily& bonds() const { return bonds_; }
  // Directed bonds the pre-cracks removed at set-up (the held points').
  size_t precrack_bonds() const { return precrack_bonds_; }
  // Per held point: within one horizon of a pre-crack tip; next to a pre-crack (where the crack
  // tip search starts).
  const std::vector<uint8_t>& near_tip() const { return near_tip_; }
  const std::vector<uint8_t>& crack_seed() const { return crack_seed_; }

  // The lattice the whole body's points lie on; nullopt for a point set on none.
  const std::optional<Lattice>& lattice() const { return lattice_; }
  // The whole body's points (every rank holds them, in its own numbering); on one process points().
  const Points& whole() const { return decomp_ ? whole_ : points_; }
  // This rank's part of a body decomposed over two or more MPI ranks; nullopt on one process.
  const std::optional<Decomposition>& decomposition() const { return decomp_; }
  // The owned points among the held ones: all of them on one process.
  PointRange owned() const { return decomp_ ? PointRange{decomp_->owned_begin, decomp_->owned_end} : PointRange{0, points_.n}; }

private:
  friend class System;  // the builder
  Points points_, whole_;
  std::vector<int32_t> region_;
  std::vector<double> spacing_, horizon_;
  double delta_ = 0;
  BondFamily bonds_;
  size_t precrack_bonds_ = 0;
  std::vector<uint8_t> near_tip_, crack_seed_;
  std::optional<Lattice> lattice_;
  std::optional<Decomposition> decomp_;
};

}  // namespace pdlab
