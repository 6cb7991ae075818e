find_package(doctest REQUIRED)
# Test sources are compiled into the executables themselves: doctest cases in a static library
# are dropped at link time (../shared/style.md).
add_executable(pdlab_verification test_main.cpp test_verification.cpp)
target_link_libraries(pdlab_verification PRIVATE pdlab_core doctest::doctest)
add_test(NAME verification COMMAND pdlab_verification)
set_tests_properties(verification PROPERTIES LABELS verification)
