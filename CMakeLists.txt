# pdlab: peridynamics for dynamic fracture in functionally graded materials.
# HDF5's CMake finder needs the C language enabled (see ../shared/style.md).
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

find_package(SUNDIALS REQUIRED COMPONENTS arkode nvecserial)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)

add_compile_options(-Wall -Wextra)

# --- the core library: framework (engine, config, output) + built-in plugins (models) ---
file(GLOB PDLAB_FRAMEWORK_SOURCES CONFIGURE_DEPENDS framework/src/*.cpp)
file(GLOB_RECURSE PDLAB_MODEL_SOURCES CONFIGURE_DEPENDS models/*.cpp)
add_library(pdlab_core STATIC ${PDLAB_FRAMEWORK_SOURCES} ${PDLAB_MODEL_SOURCES})
target_include_directories(pdlab_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/framework/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/models)
target_compile_definitions(pdlab_core PUBLIC
  PDLAB_VERSION="${PROJECT_VERSION}"
  PDLAB_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(pdlab_core PUBLIC
  tomlplusplus::tomlplusplus fmt::fmt nlohmann_json::nlohmann_json
  OpenMP::OpenMP_CXX Eigen3::Eigen
  PRIVATE SUNDIALS::arkode SUNDIALS::nvecserial hdf5::hdf5)

# --- the command line ---
add_executable(pdlab tools/pdlab/main.cpp)
target_link_libraries(pdlab PRIVATE pdlab_core CLI11::CLI11)

if(PDLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PDLAB_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
