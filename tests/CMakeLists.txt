find_package(doctest REQUIRED)
# Test sources are compiled into the executables themselves: doctest cases in a static library
# are dropped at link time (../shared/style.md). One executable per area, each a ctest label.
function(pdlab_test name label)
  add_executable(${name} test_main.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE pdlab_core doctest::doctest)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE PDLAB_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                             PDLAB_EXE="$<TARGET_FILE:pdlab>")
  add_dependencies(${name} pdlab)
  add_test(NAME ${name} COMMAND ${name})
  # Idle OpenMP threads sleep instead of spinning: with ctest -j2 on two cores, spinning barriers
  # of one test steal the other's core and slow both many times over.
  set_tests_properties(${name} PROPERTIES LABELS ${label} ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endfunction()

pdlab_test(test_verification verification test_verification.cpp)
pdlab_test(test_config config test_config.cpp)
pdlab_test(test_arkode verification test_arkode.cpp)


# Speed never changes an answer (issue 8): threads, instruction sets, mixed against double precision.
pdlab_test(test_performance performance test_performance.cpp)
set_tests_properties(test_performance PROPERTIES TIMEOUT 300)

# Robustness (issue 7): checkpoint/resume, output integrity, fuzz regressions. Reads fields.h5 itself.
pdlab_test(test_robustness robustness test_robustness.cpp)
target_link_libraries(test_robustness PRIVATE hdf5::hdf5)
target_compile_definitions(test_robustness PRIVATE PDLAB_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz")
