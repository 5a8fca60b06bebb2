# Tests of millsim_pbm: verification against closed forms (Eq. 4, Austin–Luckie B, Reid) and
# the matrix exponential. All fast (default ctest run).
add_executable(test_pbm
  test_grid_rates.cpp test_breakage.cpp test_solver.cpp test_reference.cpp test_psd.cpp)
millsim_target_defaults(test_pbm)
target_link_libraries(test_pbm PRIVATE millsim_pbm GTest::gtest_main)
gtest_discover_tests(test_pbm PROPERTIES LABELS "pbm")
