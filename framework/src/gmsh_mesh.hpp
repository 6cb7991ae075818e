// The Gmsh half of read_mesh (point_source.hpp): compiled only where CMake found Gmsh
// (PDLAB_HAVE_GMSH; gmsh_mesh.cpp), so that a build without it stays under pdlab's own licence.
#pragma once
#include <string>

#include "pdlab/point_source.hpp"

namespace pdlab::detail {

// The points of a .geo (meshed in 2D) or .msh file, unchecked (read_mesh validates them).
PointCloud gmsh_points(const std::string& path);

}  // namespace pdlab::detail
