add_executable(test_io test_case.cpp test_h5.cpp)
millsim_target_defaults(test_io)
target_link_libraries(test_io PRIVATE millsim_io GTest::gtest_main)
gtest_discover_tests(test_io PROPERTIES LABELS "apps")

# The bad-input corpus runs the real millsim program on every file of bad_cases/.
add_executable(test_bad_input test_bad_input.cpp)
millsim_target_defaults(test_bad_input)
target_link_libraries(test_bad_input PRIVATE GTest::gtest_main)
target_compile_definitions(test_bad_input PRIVATE
  MILLSIM_EXE="$<TARGET_FILE:millsim>"
  MILLSIM_BAD_CASES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_cases")
add_dependencies(test_bad_input millsim)
gtest_discover_tests(test_bad_input PROPERTIES LABELS "apps")

# Issue 6 faults with the real program: SIGTERM / SIGKILL, --resume, numerical-fault exit.
add_executable(test_faults test_faults.cpp)
millsim_target_defaults(test_faults)
target_link_libraries(test_faults PRIVATE millsim_io GTest::gtest_main)
target_compile_definitions(test_faults PRIVATE MILLSIM_EXE="$<TARGET_FILE:millsim>"
                           MILLSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_faults millsim)
gtest_discover_tests(test_faults PROPERTIES LABELS "apps")

# The progress reporter's rendering (terminal line, log lines, rate limiting, time left).
add_executable(test_progress test_progress.cpp)
millsim_target_defaults(test_progress)
target_link_libraries(test_progress PRIVATE millsim_io GTest::gtest_main)
gtest_discover_tests(test_progress PROPERTIES LABELS "apps")

# The spectrum's file layout, today's and the one before the friction channels.
add_executable(test_spectrum_file test_spectrum_file.cpp)
millsim_target_defaults(test_spectrum_file)
target_link_libraries(test_spectrum_file PRIVATE millsim_io millsim_coupling GTest::gtest_main)
gtest_discover_tests(test_spectrum_file PROPERTIES LABELS "apps")
