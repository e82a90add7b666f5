# PD unit tests (pd_core only; no bus needed).
add_executable(pd_tests pd_operator_test.cpp pd_solver_test.cpp pd_scene_test.cpp)
target_link_libraries(pd_tests PRIVATE pd_core GTest::gtest_main)
gtest_discover_tests(pd_tests DISCOVERY_TIMEOUT 30)

# The participant class needs the SDK (obm_protocol) for its base class.
if(TARGET pd_participant)
  add_executable(pd_participant_tests pd_participant_test.cpp)
  target_link_libraries(pd_participant_tests PRIVATE pd_participant GTest::gtest_main)
  gtest_discover_tests(pd_participant_tests DISCOVERY_TIMEOUT 30)
endif()
