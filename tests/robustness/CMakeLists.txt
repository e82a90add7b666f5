# Robustness tests: faults of the participants and of the bus,
# unit invariance of the coupled prenotched bar, a corpus of malformed scenes
# and meshes, and a hostile process on the bus of a live run.
add_executable(bus_noise bus_noise.cpp)
# Publishes raw bytes: LCM, and the bus's envelope from the protocol library.
target_link_libraries(bus_noise PRIVATE obm_protocol ${LCM_LIBRARY})
target_include_directories(bus_noise PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)
# An outsider without the run's key: replays, alters and forges messages.
add_executable(bus_attacker bus_attacker.cpp)
target_link_libraries(bus_attacker PRIVATE obm_protocol ${LCM_LIBRARY})
target_include_directories(bus_attacker PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)

set(OBM_ROBUSTNESS_CASES lossy_bus_30 hang crash_at_setup crash_mid_run coordinator_killed restart resume_budget resume_settled
    bus_noise bad_inputs unit_invariance unit_invariance_optimum
    interrupt_sigint interrupt_sigterm record_summary lcmlog_summary_bad_files
    bus_attacker bus_key_missing bus_key_wrong)
foreach(case ${OBM_ROBUSTNESS_CASES})
  add_test(NAME robust.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/robustness_cases.sh ${case})
  set_tests_properties(robust.${case} PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 200)
endforeach()
