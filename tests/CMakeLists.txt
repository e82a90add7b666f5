include(GoogleTest)
add_executable(common_tests unit/scene_test.cpp unit/condition_test.cpp unit/cli_test.cpp)
target_link_libraries(common_tests PRIVATE obm_common obm_solver_support GTest::gtest_main)
gtest_discover_tests(common_tests)

add_executable(support_tests unit/support_test.cpp)
target_link_libraries(support_tests PRIVATE obm_solver_support obm_hdf5 GTest::gtest_main)
gtest_discover_tests(support_tests)

foreach(part participants pd fe framework scenes robustness sdk)
  add_subdirectory(${part})
endforeach()
