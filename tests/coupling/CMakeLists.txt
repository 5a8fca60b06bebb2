# Coupling tests: Eq. 7 on synthetic spectra with hand-computed answers, threshold handling,
# batch-means intervals, the fit, the refresh loop.
add_executable(test_coupling test_rates.cpp test_fit.cpp test_refresh.cpp)
millsim_target_defaults(test_coupling)
target_link_libraries(test_coupling PRIVATE millsim_coupling Eigen3::Eigen GTest::gtest_main)
gtest_discover_tests(test_coupling PROPERTIES LABELS "coupling")
