# ccx_participant: its decks, results files and failures, and its solves
# against fe_solver's (every solve a real ccx run).
add_executable(calculix_participant_test calculix_participant_test.cpp)
target_link_libraries(calculix_participant_test PRIVATE calculix_core GTest::gtest_main)
gtest_discover_tests(calculix_participant_test PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning DISCOVERY_TIMEOUT 30)
