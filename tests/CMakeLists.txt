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
# arkode_vector.hpp and the serial vector its stage-copy test builds on
target_include_directories(test_arkode PRIVATE ${PROJECT_SOURCE_DIR}/models)
target_link_libraries(test_arkode PRIVATE SUNDIALS::nvecserial)
pdlab_test(test_cracks verification test_cracks.cpp)
pdlab_test(test_loads verification test_loads.cpp)
pdlab_test(test_docs config test_docs.cpp)
pdlab_test(test_shapes verification test_shapes.cpp)
pdlab_test(test_state_based verification test_state_based.cpp)
# Every registered right-hand side through the same checks of the RightHandSide contract.
pdlab_test(test_conformance verification test_conformance.cpp)
pdlab_test(test_critical_energy verification test_critical_energy.cpp)
pdlab_test(test_j_integral verification test_j_integral.cpp)
pdlab_test(test_quasi_static verification test_quasi_static.cpp)
pdlab_test(test_stress_intensity verification test_stress_intensity.cpp)
# Its cases of doctest suite "slow" (the larger plates, about a minute and more each on two cores)
# are skipped by the plain run and run by this entry, label slow (not in the sanitizer suite).
add_test(NAME test_stress_intensity_slow COMMAND test_stress_intensity --test-suite=slow --no-skip)
set_tests_properties(test_stress_intensity_slow PROPERTIES LABELS slow TIMEOUT 900 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
pdlab_test(test_registry registry test_registry.cpp)
pdlab_test(test_observers registry test_observers.cpp test_system.cpp)
pdlab_test(test_comm mpi test_comm.cpp)
# The lattice's users (crack tracking, shapes, loads, the J-integral probe) on point sets on no
# lattice: clouds built by hand, a point file and, in a build with Gmsh, meshes (read through
# libpdlab's mesh reader, whose Gmsh leaks on its own as test_point_source's note says).
pdlab_test(test_cloud_lattice_free verification test_cloud_lattice_free.cpp)
if(PDLAB_HAVE_GMSH)
  set_property(TEST test_cloud_lattice_free APPEND PROPERTY ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_gmsh.supp")
endif()

# The decomposition of every rank computed on one process: curve ranges of points not on a
# lattice, strips of a lattice, and the work units the mixed-precision loops group rows into.
pdlab_test(test_decomposition mpi test_decomposition.cpp)
target_include_directories(test_decomposition PRIVATE ${PROJECT_SOURCE_DIR}/models)
# Points not on one lattice: point files (HDF5 written by the test itself) and, in a build with
# Gmsh, meshes (the test reads Gmsh's own mesh nodes to compute the chords' segments).
pdlab_test(test_point_source verification test_point_source.cpp)
target_link_libraries(test_point_source PRIVATE hdf5::hdf5)
if(PDLAB_HAVE_GMSH)
  target_include_directories(test_point_source SYSTEM PRIVATE ${GMSH_INCLUDE_DIR})
  target_link_libraries(test_point_source PRIVATE ${GMSH_LIBRARY})
  target_compile_definitions(test_point_source PRIVATE PDLAB_HAVE_GMSH=1)
  # Gmsh's own leak on a syntax error is not pdlab's (ASan + UBSan suite, .ci/run).
  set_property(TEST test_point_source APPEND PROPERTY ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_gmsh.supp")
endif()

# fields.h5 / fields.xmf of a point set on no lattice built by hand (and a lattice body's index
# byte for byte), each file checked by tests/output/check_xdmf.py as well.
pdlab_test(test_output output test_output.cpp)
target_link_libraries(test_output PRIVATE hdf5::hdf5)
target_compile_definitions(test_output PRIVATE PDLAB_TESTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# The pictures of points on no lattice (tools/pdlab_io.py, tools/plot_fields.py) on a fields.h5
# the test writes itself: a jittered point set with a hole, its triangulation's masked triangles.
add_test(NAME output_point_pictures
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/output/test_point_pictures.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(output_point_pictures PROPERTIES LABELS output TIMEOUT 120)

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
                  plugins/walkthrough/minimum.cpp plugins/walkthrough/symplectic_euler.cpp
                  plugins/walkthrough/momentum.cpp plugins/walkthrough/displacement_probe.cpp)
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

# The failure-rule study's dissipation measure (tools/failure_rules.py, docs/failure_rules.md):
# the lattice count of bonds crossing a line against the continuum count 2 d^3 / (3 dx^4) and a
# count by hand, the line energies against docs/model.md sec. 2a (0.82 and 0.92 G0) and G0,
# and the window measure on a synthetic straight crack of known dissipation per unit area.
add_test(NAME failure_rules_measure COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/failure_rules.py --self-test)
set_tests_properties(failure_rules_measure PROPERTIES LABELS verification)

# Output layout (docs/output.md). One short run of tests/data/small_plate.toml with every field;
# then fields.xmf is checked against fields.h5 as ParaView's XDMF readers need it (Vector = 3
# components, dimensions of the datasets, Node centring, Polyvertex topology, XY geometry from
# /coordinates, a unit on every dataset), and, where Debian's paraview and python3-paraview are
# installed (about 1 GB: not in tools/setup.sh), ParaView itself reads it headless and
# WarpByVector moves every point by its displacement. Without pvbatch that test is skipped.
set(PDLAB_FIELDS_RUN ${CMAKE_CURRENT_BINARY_DIR}/output_fields)
add_test(NAME output_fields_run
         COMMAND $<TARGET_FILE:pdlab> run ${CMAKE_CURRENT_SOURCE_DIR}/data/small_plate.toml -o ${PDLAB_FIELDS_RUN} -q -t 1
                 --set "output.fields=[\"damage\",\"strain_energy_density\",\"displacement\",\"velocity\",\"E\",\"rho\",\"G0\"]")
set_tests_properties(output_fields_run PROPERTIES FIXTURES_SETUP output_fields LABELS output)
add_test(NAME xdmf_layout COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/output/check_xdmf.py ${PDLAB_FIELDS_RUN})
find_program(PDLAB_PVBATCH pvbatch)
if(PDLAB_PVBATCH)
  add_test(NAME xdmf_paraview COMMAND ${PDLAB_PVBATCH} ${CMAKE_CURRENT_SOURCE_DIR}/output/paraview_warp.py ${PDLAB_FIELDS_RUN})
  set_tests_properties(xdmf_paraview PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
else()
  add_test(NAME xdmf_paraview COMMAND ${CMAKE_COMMAND} -E echo "pvbatch not found (Debian paraview, python3-paraview): skipped")
  set_tests_properties(xdmf_paraview PROPERTIES SKIP_REGULAR_EXPRESSION "skipped")
endif()
# The h5py example of docs/output.md runs on it as written.
add_test(NAME output_doc_example COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/output/run_doc_example.py
         ${PROJECT_SOURCE_DIR}/docs/output.md ${PDLAB_FIELDS_RUN})
set_tests_properties(xdmf_layout xdmf_paraview output_doc_example PROPERTIES FIXTURES_REQUIRED output_fields LABELS output)
# The same for a body on no lattice (a mesh of triangles, in a build with Gmsh): fields.h5 with
# each point's spacing and area, fields.xmf with the spacing attribute, and the pictures drawn.
if(PDLAB_HAVE_GMSH)
  set(PDLAB_POINTS_RUN ${CMAKE_CURRENT_BINARY_DIR}/output_points)
  add_test(NAME output_points_run
           COMMAND $<TARGET_FILE:pdlab> run ${CMAKE_CURRENT_SOURCE_DIR}/data/mesh_fields.toml -o ${PDLAB_POINTS_RUN} -q -t 1)
  set_tests_properties(output_points_run PROPERTIES FIXTURES_SETUP output_points LABELS output
                       ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_gmsh.supp")
  add_test(NAME xdmf_layout_points COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/output/check_xdmf.py ${PDLAB_POINTS_RUN})
  set_tests_properties(xdmf_layout_points PROPERTIES FIXTURES_REQUIRED output_points LABELS output)
endif()

# MPI (docs/scaling.md): mpirun --oversubscribe -np 1..4 pdlab run on a cracking plate, bit for bit
# the plain run (summary, history, fields, every bond's broken flag). Not in sanitizer builds:
# OpenMPI's own allocations read as leaks there.
if(PDLAB_MPI AND MPIEXEC_EXECUTABLE AND NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_executable(mpi_broken_flags mpi/broken_flags.cpp)
  target_link_libraries(mpi_broken_flags PRIVATE pdlab_core)
  # One run of mpi/identity.py: the experiment tests/data/TOML under mpirun on several rank counts
  # against the plain run, in the build folder FOLDER; further arguments (--ranks, key=value) go
  # to the script.
  function(pdlab_mpi_identity name toml folder)
    add_test(NAME ${name}
             COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/identity.py $<TARGET_FILE:pdlab>
                     $<TARGET_FILE:mpi_broken_flags> ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/data/${toml}
                     ${CMAKE_CURRENT_BINARY_DIR}/${folder} ${ARGN})
    set_tests_properties(${name} PROPERTIES LABELS mpi TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
  endfunction()
  pdlab_mpi_identity(test_mpi mpi_plate.toml mpi_identity)
  # The ghost exchange of curve ranges (points not on a lattice) under mpirun -np 2, 3, 4: every
  # ghost receives its owner's values, sends of several runs to one peer packed into one message.
  add_executable(mpi_cloud_exchange mpi/cloud_exchange.cpp)
  target_link_libraries(mpi_cloud_exchange PRIVATE pdlab_core)
  foreach(np 2 3 4)
    add_test(NAME test_mpi_cloud_exchange_${np}
             COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --allow-run-as-root -np ${np} $<TARGET_FILE:mpi_cloud_exchange>)
    set_tests_properties(test_mpi_cloud_exchange_${np} PROPERTIES LABELS mpi TIMEOUT 120 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;OMP_NUM_THREADS=1")
  endforeach()
  # ARKODE over ranks (SUNDIALS' parallel vector): a fixed-step and an adaptive Runge-Kutta run on
  # 2 and 3 ranks, bit for bit the plain run; the adaptive one's steps come from the error test's
  # norm, which is summed across the ranks in one process's order.
  foreach(mode fixed adaptive)
    if(mode STREQUAL "adaptive")
      set(arkode_sets time.arkode.adaptive=true time.arkode.rtol=1e-5 time.arkode.atol=1e-9)
    else()
      set(arkode_sets time.arkode.adaptive=false)
    endif()
    pdlab_mpi_identity(test_mpi_arkode_${mode} mpi_plate.toml mpi_arkode_${mode} --ranks 2,3
                       time.integrator=arkode time.arkode.method=ARKODE_BOGACKI_SHAMPINE_4_2_3 ${arkode_sets})
  endforeach()
  # A body from a point file (jittered points of unequal areas, renumbered along a Hilbert curve)
  # over ranks: ranges of the curve balanced by bonds, a cracking plate, bit for bit the plain run.
  pdlab_mpi_identity(test_mpi_cloud mpi_cloud.toml mpi_cloud)
  # A plate meshed by Gmsh on every rank (its physical curves loaded) over 1 to 4 ranks.
  if(PDLAB_HAVE_GMSH)
    pdlab_mpi_identity(test_mpi_mesh mpi_mesh.toml mpi_mesh)
  endif()
  # The state-based model on the point-file plate over 3 ranks: its ghosts' 1/m, X and Z across ragged range edges.
  pdlab_mpi_identity(test_mpi_cloud_state_based mpi_cloud.toml mpi_cloud_state_based --ranks 3 model.rhs=state_based
                     model.state_based.nu=0.25)
  # A shaped body over ranks (a hole, an added polygon, cut volumes, a region traction): strips
  # of its lattice rows balanced by bonds, bit for bit the plain run.
  pdlab_mpi_identity(test_mpi_shapes mpi_shape.toml mpi_shapes)
  # The state-based model over ranks: its ghosts' 1/m, tau, X and Z come from their owners.
  pdlab_mpi_identity(test_mpi_state_based mpi_plate.toml mpi_state_based --ranks 2,3 model.rhs=state_based
                     model.state_based.nu=0.25)
  # An observer from a plugin library (the walkthrough momentum observer) over 2 and 3 ranks: its
  # sums over the points, through RunContext::ranks, bit for bit the plain run's.
  add_test(NAME test_mpi_observer
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/observer.py $<TARGET_FILE:pdlab> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/data/mpi_plate.toml ${CMAKE_CURRENT_BINARY_DIR}/mpi_observer
                   $<TARGET_FILE:plugin_walkthrough>)
  set_tests_properties(test_mpi_observer PROPERTIES LABELS mpi TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
  # Loads that vary per point (pressure_profile, spring) over 2 and 3 ranks: each rank's points'
  # forces, the springs' energy and the loads' power summed over the ranks, bit for bit.
  pdlab_mpi_identity(test_mpi_loads mpi_loads.toml mpi_loads --ranks 2,3)
  # A study file under mpirun -np 2, 4, 5: whole variants on groups of ranks, each variant's
  # results and the index those of the plain one-process study. One variant steps with the
  # walkthrough plugin's symplectic Euler, an integrator that does not run decomposed.
  add_test(NAME test_mpi_study
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/study.py $<TARGET_FILE:pdlab> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/data/mpi_study.toml ${CMAKE_CURRENT_BINARY_DIR}/mpi_study
                   $<TARGET_FILE:plugin_walkthrough>)
  set_tests_properties(test_mpi_study PROPERTIES LABELS mpi TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
  # Checkpoints over 2 and 3 ranks: stopped, resumed on the same count bit for bit the plain run
  # (a spoiled newest step skipped by all ranks), refused on another count; last_good.h5.
  add_test(NAME test_mpi_checkpoints
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/checkpoints.py $<TARGET_FILE:pdlab>
                   $<TARGET_FILE:mpi_broken_flags> ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/data/mpi_plate.toml
                   ${CMAKE_CURRENT_BINARY_DIR}/mpi_checkpoints)
  set_tests_properties(test_mpi_checkpoints PROPERTIES LABELS mpi TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endif()

# The Python package (python/, docs/python.md): pytest under Debian's interpreter, one ctest test
# per file, with this build's package first on the path.
if(PDLAB_BUILD_PYTHON)
  foreach(area experiment sweep plugins results)
    add_test(NAME python_${area}
             COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${area}.py
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python_${area} PROPERTIES LABELS python TIMEOUT 300
                         ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PDLAB_EXE=$<TARGET_FILE:pdlab>;OMP_WAIT_POLICY=PASSIVE")
  endforeach()
  # The example runs as written (its pictures and sweep under the build tree).
  add_test(NAME python_example COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/examples/python_notebook.py
                                       ${CMAKE_CURRENT_BINARY_DIR}/python_example
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_example PROPERTIES LABELS python TIMEOUT 300
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;OMP_WAIT_POLICY=PASSIVE"
                       PASS_REGULAR_EXPRESSION "gradient_smooth_step +completed")
endif()

# Bodies from meshes and point files through the experiment file ([geometry] shape = "mesh" or
# "points"): against the lattice, against each other, and their bad input.
pdlab_test(test_mesh_body verification test_mesh_body.cpp)
if(PDLAB_HAVE_GMSH)
  set_property(TEST test_mesh_body APPEND PROPERTY ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_gmsh.supp")
endif()
