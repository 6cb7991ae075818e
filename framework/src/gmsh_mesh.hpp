// The Gmsh half of read_mesh (point_source.hpp): gmsh_mesh.cpp, built where CMake found Gmsh as
// its own module, libpdlab_gmsh.so (GPL-2.0-or-later through Gmsh), which read_mesh loads with
// dlopen on its first call. libpdlab itself does not link Gmsh: a program that reads no mesh
// neither loads Gmsh's libraries (about 80 shared objects, 0.45 s at every start) nor depends on
// them.
#pragma once
#include <string>

#include "pdlab/point_source.hpp"

// The module's entry point, looked up by name: fills `out` with the points of a .geo (meshed in
// 2D) or .msh file, unchecked (read_mesh validates them); throws InputError.
extern "C" void pdlab_gmsh_points(const std::string& path, pdlab::PointCloud& out);
using PdlabGmshPoints = void (*)(const std::string&, pdlab::PointCloud&);
inline constexpr const char* kPdlabGmshModule = "libpdlab_gmsh.so";
