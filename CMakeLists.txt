# pdlab: peridynamics for dynamic fracture in functionally graded materials.
# LANGUAGES C CXX: the HDF5 CMake finder of Debian 12 (HDF5 1.10) needs the C language enabled.
cmake_minimum_required(VERSION 3.22)
project(pdlab VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PDLAB_BUILD_TESTS "Build the doctest suite" ON)
option(PDLAB_BUILD_BENCH "Build the Google Benchmark programs" ON)
# libFuzzer target for the experiment loader (tests/fuzz/); clang only, so OFF by default.
option(PDLAB_BUILD_FUZZ "Build the libFuzzer target (needs clang)" OFF)
if(PDLAB_BUILD_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
# The Python package pdlab (python/, docs/python.md): on when pybind11 is found (Debian's
# pybind11-dev, against /usr/bin/python3), except in sanitizer builds (the fuzz target, .ci/run's
# ASan suite): a module built with -fsanitize cannot be loaded by an uninstrumented interpreter.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the interpreter the Python package is built for")
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
find_package(pybind11 CONFIG QUIET)
set(PDLAB_PYTHON_DEFAULT ${pybind11_FOUND})
if(PDLAB_BUILD_FUZZ OR CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  set(PDLAB_PYTHON_DEFAULT OFF)
endif()
option(PDLAB_BUILD_PYTHON "Build the Python package pdlab (pybind11)" ${PDLAB_PYTHON_DEFAULT})

find_package(SUNDIALS REQUIRED COMPONENTS arkode nvecserial)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# MPI domain decomposition (docs/scaling.md): `mpirun -np N pdlab run FILE`. The same binary runs
# one process, with no MPI start-up, when no MPI launcher started it (comm.hpp).
find_package(MPI COMPONENTS C QUIET)
option(PDLAB_MPI "Build the MPI domain decomposition (OpenMPI)" ${MPI_C_FOUND})
if(PDLAB_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
  find_package(SUNDIALS REQUIRED COMPONENTS nvecparallel)
endif()

# Gmsh (GPL-2.0-or-later, Debian's libgmsh-dev, which ships no CMake package): the optional mesh
# reader (point_source.hpp). Built when found; a binary built with it falls under Gmsh's licence.
option(PDLAB_GMSH "Read Gmsh geometry scripts and meshes when Gmsh (libgmsh-dev) is found" ON)
set(PDLAB_HAVE_GMSH OFF)
if(PDLAB_GMSH)
  find_path(GMSH_INCLUDE_DIR gmsh.h)
  find_library(GMSH_LIBRARY gmsh)
  if(GMSH_INCLUDE_DIR AND GMSH_LIBRARY)
    set(PDLAB_HAVE_GMSH ON)
  endif()
endif()
if(PDLAB_HAVE_GMSH)
  message(STATUS "pdlab: Gmsh found (${GMSH_LIBRARY}): the mesh reader libpdlab_gmsh.so is built (it falls under Gmsh's GPL-2.0-or-later)")
elseif(PDLAB_GMSH)
  message(STATUS "pdlab: Gmsh not found (install libgmsh-dev for the mesh reader): built without the mesh reader")
else()
  message(STATUS "pdlab: PDLAB_GMSH=OFF: built without the mesh reader")
endif()

add_compile_options(-Wall -Wextra)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# --- the core library, libpdlab.so: framework (engine, config, output) + built-in plugins (models).
# Shared, so that the pdlab executable, the tests and every plugin loaded at run time with
# --plugin (plugin_loader.hpp) link one copy and share its plugin registries.
file(GLOB_RECURSE PDLAB_FRAMEWORK_SOURCES CONFIGURE_DEPENDS framework/src/*.cpp)
file(GLOB_RECURSE PDLAB_MODEL_SOURCES CONFIGURE_DEPENDS models/*.cpp)
# The Gmsh reader is its own module (below), never part of libpdlab.
list(FILTER PDLAB_FRAMEWORK_SOURCES EXCLUDE REGEX "/gmsh_mesh\\.cpp$")
add_library(pdlab_core SHARED ${PDLAB_FRAMEWORK_SOURCES} ${PDLAB_MODEL_SOURCES})
add_library(pdlab::pdlab ALIAS pdlab_core)
set_target_properties(pdlab_core PROPERTIES OUTPUT_NAME pdlab EXPORT_NAME pdlab)
# The mixed-precision bond loops round alike on every instruction set, and velocity Verlet's point
# updates alike whether folded into the bond pass (bond_based.cpp) or not (system.cpp): no
# implicit FMA contraction.
# ARKODE's vector operations and step controller compute as SUNDIALS' serial vector and ARKODE's
# own C code do (models/integrator/arkode_vector.cpp): no contraction there either.
set_source_files_properties(models/rhs/bond_kernels.cpp models/rhs/bond_based.cpp models/rhs/state_based.cpp
                            models/rhs/common.cpp framework/src/system.cpp framework/src/system_decomposed.cpp
                            models/integrator/arkode.cpp models/integrator/arkode_vector.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The state-based loops are plain loops compiled per instruction set: no contraction either, and
# sqrt without errno so that it vectorises (its argument is clamped at 0).
set_source_files_properties(models/rhs/state_kernels.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno")
target_include_directories(pdlab_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/framework/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/models)
target_compile_features(pdlab_core PUBLIC cxx_std_20)
target_compile_definitions(pdlab_core PUBLIC
  PDLAB_VERSION="${PROJECT_VERSION}"
  $<BUILD_INTERFACE:PDLAB_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}">)
target_link_libraries(pdlab_core PUBLIC
  tomlplusplus::tomlplusplus fmt::fmt nlohmann_json::nlohmann_json
  OpenMP::OpenMP_CXX Eigen3::Eigen
  PRIVATE SUNDIALS::arkode SUNDIALS::nvecserial hdf5::hdf5 ${CMAKE_DL_LIBS})
if(PDLAB_HAVE_GMSH)
  # libpdlab_gmsh.so, beside libpdlab.so (build tree and install), loaded by read_mesh with dlopen
  # on the first mesh it reads: libpdlab does not link Gmsh, so a program that reads no mesh does
  # not load Gmsh's libraries, and only the module falls under Gmsh's GPL-2.0-or-later.
  add_library(pdlab_gmsh MODULE framework/src/gmsh_mesh.cpp)
  target_include_directories(pdlab_gmsh SYSTEM PRIVATE ${GMSH_INCLUDE_DIR})
  target_link_libraries(pdlab_gmsh PRIVATE pdlab_core ${GMSH_LIBRARY})
  set_target_properties(pdlab_gmsh PROPERTIES OUTPUT_NAME pdlab_gmsh PREFIX lib SUFFIX .so
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} INSTALL_RPATH "$ORIGIN")
  target_compile_definitions(pdlab_core PRIVATE PDLAB_HAVE_GMSH=1)
  install(TARGETS pdlab_gmsh LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
if(PDLAB_MPI)
  # SUNDIALS' parallel vector: ARKODE over MPI ranks (models/integrator/arkode.cpp).
  target_link_libraries(pdlab_core PRIVATE MPI::MPI_C SUNDIALS::nvecparallel)
  target_compile_definitions(pdlab_core PRIVATE PDLAB_MPI=1)
endif()

# --- the command line: main.cpp dispatches to one file per command ---
file(GLOB PDLAB_CLI_SOURCES CONFIGURE_DEPENDS tools/pdlab/*.cpp)
add_executable(pdlab ${PDLAB_CLI_SOURCES})
target_link_libraries(pdlab PRIVATE pdlab_core CLI11::CLI11)
if(PDLAB_HAVE_GMSH)
  add_dependencies(pdlab pdlab_gmsh)  # built with pdlab: its mesh reader loads the module
endif()
# The installed binary finds libpdlab.so relative to itself (the build tree's RPATH is automatic),
# and its run-time files (Python tools, experiments, validation/reference.toml) likewise in
# PREFIX/share/pdlab; a binary in this build tree reads them from the source tree (data_dir()).
file(RELATIVE_PATH PDLAB_BIN_TO_LIB "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_LIBDIR}")
file(RELATIVE_PATH PDLAB_BIN_TO_DATA "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_DATADIR}/pdlab")
set_target_properties(pdlab PROPERTIES INSTALL_RPATH "$ORIGIN/${PDLAB_BIN_TO_LIB}")
target_compile_definitions(pdlab PRIVATE PDLAB_BIN_TO_DATA="${PDLAB_BIN_TO_DATA}"
                           PDLAB_BUILD_DIR="$<TARGET_FILE_DIR:pdlab>")

# --- the package: cmake --install BUILD --prefix DIR, then find_package(pdlab) and pdlab::pdlab
# in a plugin's own project (docs/plugins.md, examples/out_of_tree_plugin/).
install(TARGETS pdlab_core EXPORT pdlabTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS pdlab RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# What the binary reads at run time: the plotting scripts and Python drivers, the experiments
# (pdlab list and reproduce), and validate's reference values.
file(GLOB PDLAB_PYTHON_TOOLS CONFIGURE_DEPENDS tools/*.py)
list(FILTER PDLAB_PYTHON_TOOLS EXCLUDE REGEX "check_function_length\\.py$")  # a check of the sources, not run by pdlab
install(FILES ${PDLAB_PYTHON_TOOLS} DESTINATION ${CMAKE_INSTALL_DATADIR}/pdlab/tools)
install(DIRECTORY experiments/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pdlab/experiments FILES_MATCHING PATTERN "*.toml" PATTERN "*.geo")
install(FILES validation/reference.toml DESTINATION ${CMAKE_INSTALL_DATADIR}/pdlab/validation)
install(DIRECTORY framework/include/pdlab DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
set(PDLAB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pdlab)
install(EXPORT pdlabTargets NAMESPACE pdlab:: DESTINATION ${PDLAB_CMAKE_DIR})
configure_package_config_file(cmake/pdlabConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/pdlabConfig.cmake
                              INSTALL_DESTINATION ${PDLAB_CMAKE_DIR} PATH_VARS CMAKE_INSTALL_INCLUDEDIR)
# A plugin must be built against exactly this version: the loader refuses any other.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pdlabConfigVersion.cmake
                                 COMPATIBILITY ExactVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pdlabConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pdlabConfigVersion.cmake
        DESTINATION ${PDLAB_CMAKE_DIR})

if(PDLAB_BUILD_PYTHON)
  if(NOT pybind11_FOUND OR NOT Python3_FOUND)
    message(FATAL_ERROR "PDLAB_BUILD_PYTHON needs pybind11 and Python 3 (Debian: pybind11-dev python3-dev)")
  endif()
  add_subdirectory(python)
endif()
if(PDLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PDLAB_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(PDLAB_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
