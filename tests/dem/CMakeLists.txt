add_executable(test_dem test_contact.cpp test_mill.cpp)
millsim_target_defaults(test_dem)
target_link_libraries(test_dem PRIVATE millsim_dem GTest::gtest_main)
gtest_discover_tests(test_dem PROPERTIES LABELS "dem")
