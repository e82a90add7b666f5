# ccx_participant: its decks, results files and failures, and its solves
# against fe_solver's (every solve a real ccx run).
add_executable(calculix_participant_test calculix_participant_test.cpp)
target_link_libraries(calculix_participant_test PRIVATE calculix_core GTest::gtest_main)
gtest_discover_tests(calculix_participant_test PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning DISCOVERY_TIMEOUT 30)

# On the scenes' own meshes, at the points pd_solver announces: the bar (Q1)
# and the C(T) (P1), against fe_solver.
add_executable(calculix_compare calculix_compare.cpp)
target_link_libraries(calculix_compare PRIVATE calculix_core)
foreach(scene prenotched_bar_calculix compact_tension)
  add_test(NAME calculix.${scene}_matches_fe_solver COMMAND bash -c "
    cloud=$(mktemp) && trap 'rm -f $cloud' EXIT &&
    $<TARGET_FILE:pd_solver> check ${PROJECT_SOURCE_DIR}/configs/${scene}.toml --role nonlocal --write-overlap-cloud $cloud >/dev/null 2>&1 &&
    $<TARGET_FILE:calculix_compare> ${PROJECT_SOURCE_DIR}/configs/${scene}.toml $cloud")
  set_tests_properties(calculix.${scene}_matches_fe_solver PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning TIMEOUT 600)
endforeach()

# Coupled with pd_solver over a private bus (scripts/obm): the bar against
# fe_solver's run of the same scene, and ccx killed mid-run.
foreach(case coupled killed)
  add_test(NAME calculix.${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/calculix_cases.sh ${case})
  set_tests_properties(calculix.${case} PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 900 RUN_SERIAL TRUE)
endforeach()
