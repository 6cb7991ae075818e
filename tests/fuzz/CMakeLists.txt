# libFuzzer target over the experiment loader (fuzz_config.cpp). Needs clang: configure a
# separate build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DPDLAB_BUILD_FUZZ=ON -DPDLAB_BUILD_TESTS=OFF -DPDLAB_BUILD_BENCH=OFF
# The top-level CMakeLists.txt then instruments the whole library (coverage, ASan, UBSan).
add_executable(fuzz_config fuzz_config.cpp)
target_link_libraries(fuzz_config PRIVATE pdlab_core)
target_link_options(fuzz_config PRIVATE -fsanitize=fuzzer)
