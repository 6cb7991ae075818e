// Points that do not come from the lattice: a PointCloud read from a Gmsh geometry script or mesh
// (one point per 2D element, at its centroid, with its area) or from a point file (CSV or HDF5).
// Callable from C++ (and the tests); no experiment-file key reaches these readers yet.
// Bad input is an InputError naming the file: one line, what was expected.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace pdlab {

// A named set of points: a Gmsh physical surface (the points of its elements) or a physical curve
// (the points of the 2D elements that share an edge with one of the curve's line elements).
struct PointSet {
  std::string name;
  int dim = 2;                   // 2: a physical surface, 1: a physical curve
  std::vector<uint32_t> points;  // sorted, once each
  double length = 0;             // a curve's length, the sum of its line elements' [m]; 0 for a surface
};

struct PointCloud {
  std::vector<double> x, y;     // reference coordinates [m]
  std::vector<double> area;     // the area each point stands for [m^2] (the thickness multiplies it)
  std::vector<int32_t> region;  // per point: an index into region_names
  std::vector<std::string> region_names;
  std::vector<PointSet> sets;   // named point sets (meshes: the physical groups)
  // Optional per-point material properties: empty, or one value per point.
  std::vector<double> E, rho, G0;  // [Pa], [kg/m^3], [J/m^2]
  size_t size() const { return x.size(); }
  const PointSet* set(const std::string& name) const;  // nullptr when there is none
};

// The cloud's spacing: h_i = sqrt(area_i), the side of the square cell of point i's area (dx on a
// lattice), and the nearest-neighbour distances.
struct SpacingSummary {
  size_t points = 0;
  double area = 0;          // sum of the areas [m^2]
  double mean_size = 0;     // sqrt(area / points): the dx of a lattice with as many points [m]
  double min_size = 0, max_size = 0;        // min and max of h_i [m]
  double min_nearest = 0, max_nearest = 0;  // min and max nearest-neighbour distance [m]
};
SpacingSummary summarize(const PointCloud& c);

// Whether this build reads meshes (it was built with Gmsh, libgmsh-dev).
bool mesh_reader_available();

// A Gmsh file: `.geo` (meshed in 2D at read time) or `.msh`. One point per 2D element (any
// order; its corner nodes make the polygon) at the polygon's centroid, with the polygon's area.
// Physical surfaces become regions (and sets); physical curves become boundary sets. Without
// physical surfaces every 2D element is a point of one region, "body". Gmsh prints nothing;
// its errors come back as "file: gmsh: <its first error line>".
PointCloud read_mesh(const std::string& path);

// A point file: `.csv` (a header line naming at least x, y, area, and optionally region, E,
// rho, G0; '#' lines and blank lines skipped; numbers as strtod reads them, hex floats included)
// or `.h5` / `.hdf5` (1-D datasets of those names; region as integers).
PointCloud read_points(const std::string& path);

// The checks every source passes: sizes agree, areas positive and finite, coordinates finite,
// no two points at the same coordinates, properties positive and finite. Throws InputError
// naming `file`.
void validate_cloud(const PointCloud& c, const std::string& file);

}  // namespace pdlab
