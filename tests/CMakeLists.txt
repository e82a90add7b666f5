include(GoogleTest)
add_executable(common_tests unit/scene_test.cpp unit/condition_test.cpp unit/cli_test.cpp)
target_link_libraries(common_tests PRIVATE obm_common obm_numerics GTest::gtest_main)
gtest_discover_tests(common_tests)

add_executable(support_tests unit/support_test.cpp)
target_link_libraries(support_tests PRIVATE obm_numerics obm_hdf5 GTest::gtest_main)
gtest_discover_tests(support_tests)

add_executable(authentication_tests unit/authentication_test.cpp)
target_link_libraries(authentication_tests PRIVATE obm_protocol GTest::gtest_main)
target_include_directories(authentication_tests PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)
gtest_discover_tests(authentication_tests)

foreach(part participants pd fe coordinator framework scenes robustness sdk layers docs calculix)
  add_subdirectory(${part})
endforeach()
