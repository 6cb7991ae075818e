add_executable(pdlab_bench bench_rhs.cpp)
target_link_libraries(pdlab_bench PRIVATE pdlab_core benchmark::benchmark)
# BM_whole_run starts the pdlab program of this build.
target_compile_definitions(pdlab_bench PRIVATE PDLAB_EXE="$<TARGET_FILE:pdlab>")
add_dependencies(pdlab_bench pdlab)
if(PDLAB_MPI AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(pdlab_bench PRIVATE PDLAB_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
