// The discretised plate: points (structure of arrays) and the bond family (CSR).
// Grid rule: cell-centred. nx = round(length/dx), ny = round(width/dx) cells of exactly dx x dx,
// one point at each cell centre, (i + 1/2) dx. Each point's volume is dx^2 * thickness, so the
// points tile the plate. The paper's counts, (nx + 2)(ny + 2), come from a node grid with one
// more row and column each side; ours are nx * ny (22496 instead of 23256 for 152 x 37 mm at
// 0.5 mm). Where length/dx is not an integer, the grid covers nx*dx, which the summary reports.
// Any other body (shapes.hpp) sits on the same kind of lattice, anchored at its bounding box's
// corner (x0, y0): its points are the lattice cells it holds, numbered row by row (x fastest),
// and `lattice` maps each cell to its point.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace pdlab {

struct Points {
  size_t n = 0;
  int nx = 0, ny = 0;
  double dx = 0, thickness = 1;
  std::vector<double> x, y;   // reference coordinates [m]
  std::vector<double> vol;    // dx^2 * thickness [m^3]
  std::vector<double> rho;    // density [kg/m^3]
  std::vector<double> E;      // Young's modulus [Pa]
  std::vector<double> G0;     // fracture energy [J/m^2]
  // The point a model may take displacements relative to (bond_based's float copy of u - u_c):
  // the whole plate's point nearest its centroid. Set where these points are one rank's part of
  // a decomposed plate (decomposition.hpp); SIZE_MAX: the model finds it among these points.
  size_t anchor = SIZE_MAX;
  // Whether the points lie on one lattice (the grid rule above; shapes.hpp). A point set that
  // does not (a mesh's element centroids, a point file: point_source.hpp) has on_lattice = false,
  // nx = ny = 0, no lattice map, dx the mean spacing sqrt(area / n) (a length scale only), x0, y0
  // the corner of the box its cells span, and its spacing per point in h; col, row and at must not
  // be called on it.
  bool on_lattice = true;
  // Per point: the side of the square of its area, sqrt(vol / thickness) [m]; empty on a lattice,
  // where every point's is dx.
  std::vector<double> h;
  double spacing(size_t k) const { return h.empty() ? dx : h[k]; }
  size_t index(int i, int j) const { return static_cast<size_t>(j) * nx + i; }
  // The lattice: its corner [m], and for a body that is not the full nx x ny grid the point at
  // each cell j nx + i (-1: none) and the cell of each point. Both empty on the full grid, where
  // point index(i, j) is cell (i, j). Empty too on one rank's part of a decomposed body.
  double x0 = 0, y0 = 0;
  std::vector<int32_t> lattice;
  std::vector<uint32_t> cell;
  bool full_grid() const { return on_lattice && lattice.empty(); }
  int col(size_t k) const { return static_cast<int>((cell.empty() ? k : cell[k]) % static_cast<size_t>(nx)); }
  int row(size_t k) const { return static_cast<int>((cell.empty() ? k : cell[k]) / static_cast<size_t>(nx)); }
  // The point at lattice cell (i, j), -1 where there is none (or (i, j) lies off the lattice).
  long at(int i, int j) const {
    if (i < 0 || j < 0 || i >= nx || j >= ny) return -1;
    return lattice.empty() ? static_cast<long>(index(i, j)) : lattice[index(i, j)];
  }
};

// Directed bonds i -> j in CSR order (row i holds i's family, sorted by j). Every pair appears
// twice (i->j and j->i, linked by `twin`). The family holds geometry and the bonds' state only:
// every constant a right-hand side derives from it (force constants, break thresholds, float
// copies) is that model's own (plugins.hpp). Twins always break together.
struct BondFamily {
  // The twin of a bond whose twin is not held here: its other end is a ghost point of one rank's
  // part of a decomposed plate (decomposition.hpp), whose family is empty.
  static constexpr uint32_t kNoTwin = UINT32_MAX;
  std::vector<uint32_t> offset;  // n + 1
  std::vector<uint32_t> nbr;     // j of each bond
  std::vector<uint32_t> twin;    // index of j->i
  std::vector<double> len;       // |xi| [m]
  std::vector<double> beta;      // partial-volume factor in (0, 1]
  std::vector<double> wv;        // beta * V_j: the weight damage counts [m^3]
  std::vector<uint8_t> broken;     // 1 once broken (pre-cracks included)
  // 0 where a bond never breaks: fracture off ([model] fracture = false) or a bond touching a
  // [[no_fail]] box. Set by the framework before the right-hand side's setup, read by it there.
  std::vector<uint8_t> breakable;
  // Per point (n): 1 once row i lost a bond since the damage field was last brought up to date.
  // Whatever breaks a bond sets it; System::damage() recounts those rows only and clears them.
  std::vector<uint8_t> row_broke;
  size_t size() const { return nbr.size(); }
};

struct MaterialProps {
  double E = 0, rho = 0, G0 = 0;
};

}  // namespace pdlab
