# The Python package pdlab: the compiled module _pdlab (pybind11, against Debian's
# /usr/bin/python3) and the pure-Python files around it, laid out as an importable package in
# BUILD/python/pdlab/ and installed into PREFIX/lib/python3.X/dist-packages/pdlab/.
# NO_EXTRAS: no LTO or stripping; the module is thin glue around libpdlab.
pybind11_add_module(_pdlab MODULE NO_EXTRAS src/module.cpp src/experiment.cpp src/sweep.cpp src/plugins.cpp)
target_link_libraries(_pdlab PRIVATE pdlab_core)
set(PDLAB_PY_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/pdlab)
set_target_properties(_pdlab PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PDLAB_PY_PACKAGE_DIR})

set(PDLAB_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "where cmake --install puts the Python package pdlab, relative to the prefix")
# An installed module finds libpdlab.so and PREFIX/share/pdlab relative to itself.
file(RELATIVE_PATH PDLAB_PY_TO_LIB "/${PDLAB_PYTHON_INSTALL_DIR}/pdlab" "/${CMAKE_INSTALL_LIBDIR}")
file(RELATIVE_PATH PDLAB_PY_TO_DATA "/${PDLAB_PYTHON_INSTALL_DIR}/pdlab" "/${CMAKE_INSTALL_DATADIR}/pdlab")
set_target_properties(_pdlab PROPERTIES INSTALL_RPATH "$ORIGIN/${PDLAB_PY_TO_LIB}")
target_compile_definitions(_pdlab PRIVATE PDLAB_BUILD_PACKAGE_DIR="${PDLAB_PY_PACKAGE_DIR}"
                           PDLAB_PACKAGE_TO_DATA="${PDLAB_PY_TO_DATA}")

# The pure-Python files, copied next to the module at build time.
file(GLOB PDLAB_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pdlab/*.py)
set(PDLAB_PY_COPIES)
foreach(f ${PDLAB_PY_FILES})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${PDLAB_PY_PACKAGE_DIR}/${n} COMMAND ${CMAKE_COMMAND} -E copy ${f} ${PDLAB_PY_PACKAGE_DIR}/${n}
                     DEPENDS ${f} COMMENT "pdlab python: ${n}" VERBATIM)
  list(APPEND PDLAB_PY_COPIES ${PDLAB_PY_PACKAGE_DIR}/${n})
endforeach()
add_custom_target(pdlab_python ALL DEPENDS ${PDLAB_PY_COPIES})
add_dependencies(_pdlab pdlab_python)

install(TARGETS _pdlab LIBRARY DESTINATION ${PDLAB_PYTHON_INSTALL_DIR}/pdlab)
install(FILES ${PDLAB_PY_FILES} DESTINATION ${PDLAB_PYTHON_INSTALL_DIR}/pdlab)
