add_executable(pdlab_bench bench_rhs.cpp)
target_link_libraries(pdlab_bench PRIVATE pdlab_core benchmark::benchmark)
