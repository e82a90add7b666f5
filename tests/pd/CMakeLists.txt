# PD unit tests (pd_core only; no bus needed).
add_executable(pd_tests pd_operator_test.cpp pd_solver_test.cpp pd_scene_test.cpp)
target_link_libraries(pd_tests PRIVATE pd_core GTest::gtest_main)
gtest_discover_tests(pd_tests DISCOVERY_TIMEOUT 30)
