# A pdlab plugin built outside the pdlab tree, against an installed pdlab:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<pdlab prefix> && cmake --build build
#   <pdlab prefix>/bin/pdlab run example.toml --plugin build/libgeometric.so
cmake_minimum_required(VERSION 3.22)
project(pdlab_geometric_bond LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(pdlab REQUIRED)  # the imported target pdlab::pdlab: headers, libpdlab.so, C++20

# MODULE: a library that is only ever dlopen'ed. Hidden visibility is fine: PDLAB_PLUGIN_ENTRY
# exports the two entry points, and the registries live in libpdlab.so.
add_library(geometric MODULE geometric.cpp)
target_link_libraries(geometric PRIVATE pdlab::pdlab)
set_target_properties(geometric PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(geometric PRIVATE -Wall -Wextra)
