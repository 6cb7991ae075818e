find_package(doctest REQUIRED)
# Test sources are compiled into the executables themselves: doctest cases in a static library
# are dropped at link time, like self-registering plugins. One executable per area, each a ctest label.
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
pdlab_test(test_cracks verification test_cracks.cpp)
pdlab_test(test_state_based verification test_state_based.cpp)
pdlab_test(test_registry registry test_registry.cpp)


# Plugins (docs/plugins.md). Test plugin libraries, built like a researcher's: modules
# linked to pdlab, hidden visibility. The good one (the out-of-tree example's source) sits alone
# in its folder, so that a PDLAB_PLUGIN_PATH folder entry finds only it.
function(pdlab_test_plugin target folder)
  add_library(${target} MODULE ${ARGN})
  target_link_libraries(${target} PRIVATE pdlab_core)
  set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/${folder}
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endfunction()
pdlab_test_plugin(plugin_geometric plugins_good ${PROJECT_SOURCE_DIR}/examples/out_of_tree_plugin/geometric.cpp)
set_target_properties(plugin_geometric PROPERTIES OUTPUT_NAME geometric)
pdlab_test_plugin(plugin_other_version plugins_bad plugins/other_version.cpp)
pdlab_test_plugin(plugin_duplicate plugins_bad plugins/duplicate.cpp)
pdlab_test_plugin(plugin_other_abi plugins_bad plugins/other_abi.cpp)
# docs/plugins.md's in-tree walkthrough plugins, built as one library so that the doc's code is checked.
pdlab_test_plugin(plugin_walkthrough plugins_walkthrough plugins/walkthrough.cpp plugins/walkthrough/power_cone.cpp
                  plugins/walkthrough/minimum.cpp plugins/walkthrough/symplectic_euler.cpp)
pdlab_test(test_plugins plugins test_plugins.cpp)
add_dependencies(test_plugins plugin_geometric plugin_other_version plugin_other_abi plugin_duplicate plugin_walkthrough)
target_compile_definitions(test_plugins PRIVATE PDLAB_GEOMETRIC_PLUGIN="$<TARGET_FILE:plugin_geometric>"
                           PDLAB_OTHER_VERSION_PLUGIN="$<TARGET_FILE:plugin_other_version>"
                           PDLAB_DUPLICATE_PLUGIN="$<TARGET_FILE:plugin_duplicate>"
                           PDLAB_OTHER_ABI_PLUGIN="$<TARGET_FILE:plugin_other_abi>"
                           PDLAB_WALKTHROUGH_PLUGIN="$<TARGET_FILE:plugin_walkthrough>")
# The out-of-tree recipe end to end: cmake --install this build into a temporary prefix, build
# examples/out_of_tree_plugin against it with find_package(pdlab), run it with --plugin.
pdlab_test(test_out_of_tree plugins test_out_of_tree.cpp)
target_compile_definitions(test_out_of_tree PRIVATE PDLAB_BINARY_DIR="${PROJECT_BINARY_DIR}"
                           PDLAB_CMAKE="${CMAKE_COMMAND}" PDLAB_CXX_COMPILER="${CMAKE_CXX_COMPILER}")
set_tests_properties(test_out_of_tree PROPERTIES TIMEOUT 600)

# Robustness: checkpoint/resume, output integrity, fuzz regressions. Reads fields.h5 itself.
pdlab_test(test_robustness robustness test_robustness.cpp)
target_link_libraries(test_robustness PRIVATE hdf5::hdf5)
target_compile_definitions(test_robustness PRIVATE PDLAB_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz")

# Validation: the coarse pass of pdlab validate against validation/reference.toml. Known
# misses print FAIL but pass the test; any other failed check fails it (exit 4).
add_test(NAME validation_quick
         COMMAND $<TARGET_FILE:pdlab> validate --quick --allow-known-misses --out ${CMAKE_CURRENT_BINARY_DIR}/validation_quick
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# Its progress lines name the command run (pdlab validate), not the reproduce.py it runs studies with.
set_tests_properties(validation_quick PROPERTIES LABELS validation TIMEOUT 450 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE
                     FAIL_REGULAR_EXPRESSION "pdlab reproduce:")

# Speed never changes an answer: threads, instruction sets, mixed against double precision.
pdlab_test(test_performance performance test_performance.cpp)
set_tests_properties(test_performance PROPERTIES TIMEOUT 300)

# The repository is self-contained: no tracked file points at a folder outside it
# (tools/check_self_contained.py; it checks its own detector first).
add_test(NAME self_contained COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/check_self_contained.py ${PROJECT_SOURCE_DIR})
set_tests_properties(self_contained PROPERTIES LABELS structure)
# Structure: no function in framework/, models/ or tools/pdlab/ longer than 120 lines
# (tools/check_function_length.py lists each offender as file:line name length), and the
# checker's own brace matching on tricky sources (comments, strings, raw strings, lambdas).
add_test(NAME function_length
         COMMAND /usr/bin/python3 tools/check_function_length.py framework models tools/pdlab
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME function_length_checker COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/check_function_length.py --self-test)
set_tests_properties(function_length function_length_checker PROPERTIES LABELS structure)
