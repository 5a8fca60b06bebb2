# Tests of millsim_pbm: verification against closed forms (Eq. 4, Austin–Luckie B, Reid) and
# the matrix exponential. All fast (default ctest run).
add_executable(test_pbm
  test_grid_rates.cpp test_breakage.cpp test_solver.cpp test_reference.cpp test_psd.cpp)
millsim_target_defaults(test_pbm)
target_link_libraries(test_pbm PRIVATE millsim_pbm GTest::gtest_main)
gtest_discover_tests(test_pbm PROPERTIES LABELS "pbm")

# The [pbm] case reader of the apps layer (header-only apps/pbm_case.hpp) needs millsim_io.
if(TARGET millsim_io)
  add_executable(test_pbm_case test_pbm_case.cpp)
  millsim_target_defaults(test_pbm_case)
  target_link_libraries(test_pbm_case PRIVATE millsim_pbm millsim_io GTest::gtest_main)
  gtest_discover_tests(test_pbm_case PROPERTIES LABELS "pbm")
endif()

# `millsim pbm` end to end on the shipped cases/pbm/ cases (runs the real program).
if(TARGET millsim_io AND TARGET millsim)
  add_executable(test_pbm_command test_pbm_command.cpp)
  millsim_target_defaults(test_pbm_command)
  target_link_libraries(test_pbm_command PRIVATE millsim_pbm millsim_io GTest::gtest_main)
  target_compile_definitions(test_pbm_command PRIVATE
    MILLSIM_EXE="$<TARGET_FILE:millsim>"
    MILLSIM_CASES_DIR="${PROJECT_SOURCE_DIR}/cases/pbm")
  add_dependencies(test_pbm_command millsim)
  gtest_discover_tests(test_pbm_command PROPERTIES LABELS "pbm")
endif()
