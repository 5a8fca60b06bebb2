add_executable(test_io test_case.cpp test_h5.cpp)
millsim_target_defaults(test_io)
target_link_libraries(test_io PRIVATE millsim_io GTest::gtest_main)
gtest_discover_tests(test_io PROPERTIES LABELS "apps")
