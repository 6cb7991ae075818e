// Neighbour families within a radius, in CSR form: a cell list (O(N)) and, for tests, the
// brute-force O(N^2) search it must agree with. Each row is sorted by neighbour index.
#pragma once
#include <cstdint>
#include <vector>

namespace pdlab {

struct Families {
  std::vector<uint32_t> offset, nbr;
};

Families cell_list_families(const std::vector<double>& x, const std::vector<double>& y, double radius);
Families brute_force_families(const std::vector<double>& x, const std::vector<double>& y, double radius);

// Partial-volume factor of a neighbour at distance r for horizon d and spacing dx: 1 inside
// d - dx/2, a linear ramp to 0 at d + dx/2 (the fraction of the neighbour's cell, measured along
// the bond, that lies inside the horizon; Bobaru & Ha 2011 style correction). With the
// correction off: 1 up to d, 0 beyond.
double partial_volume_factor(double r, double d, double dx, bool enabled);
// The search radius that covers every neighbour with a non-zero factor.
double search_radius(double d, double dx, bool partial_volume);

// Does bond (a, b) cross crack segment (p, q)? A crack end on the bond counts; a bond end exactly
// on the crack line counts as lying on the line's negative side (orient(p, q, .) <= 0).
bool segments_cross(double px, double py, double qx, double qy, double ax, double ay, double bx, double by);

}  // namespace pdlab
