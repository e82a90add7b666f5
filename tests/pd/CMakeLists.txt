# PD unit tests (pd_core only; no bus needed).
add_executable(pd_tests pd_operator_test.cpp pd_solver_test.cpp pd_scene_test.cpp pd_mesh_test.cpp
                        pd_reference_test.cpp pd_field_evaluation_test.cpp pd_lattice_test.cpp
                        pd_influence_test.cpp)
target_link_libraries(pd_tests PRIVATE pd_core ${GMSH_LIBRARY} GTest::gtest_main)
gtest_discover_tests(pd_tests DISCOVERY_TIMEOUT 30)

# The participant class needs the SDK (obm_protocol) for its base class.
add_executable(pd_participant_tests pd_participant_test.cpp)
target_link_libraries(pd_participant_tests PRIVATE pd_participant GTest::gtest_main)
gtest_discover_tests(pd_participant_tests DISCOVERY_TIMEOUT 30)

# The program itself: the example scene solves to round-off; a bad scene is
# refused with the key named (exit code checked by the script).
add_test(NAME PdSolverProgram.StandalonePatchScene
         COMMAND pd_solver standalone ${PROJECT_SOURCE_DIR}/configs/pd_standalone_patch.toml
                 --run-dir ${CMAKE_CURRENT_BINARY_DIR}/run_patch)
set_tests_properties(PdSolverProgram.StandalonePatchScene PROPERTIES
                     PASS_REGULAR_EXPRESSION "error_l2_relative = [0-9.]+e-1[0-9]")
add_test(NAME PdSolverProgram.BadSceneNamesKeyAndExitsWithConfigCode
         COMMAND sh -c "$<TARGET_FILE:pd_solver> standalone ${CMAKE_CURRENT_SOURCE_DIR}/data/pd_bad_horizon.toml 2>&1; echo exit=$?")
set_tests_properties(PdSolverProgram.BadSceneNamesKeyAndExitsWithConfigCode PROPERTIES
                     PASS_REGULAR_EXPRESSION "pd_bad_horizon.toml:8: pd.horizon: must be at least.*exit=2")
add_test(NAME PdSolverProgram.CheckPrenotchedBarScene
         COMMAND pd_solver check ${PROJECT_SOURCE_DIR}/configs/pd_prenotched_bar.toml)
set_tests_properties(PdSolverProgram.CheckPrenotchedBarScene PROPERTIES
                     PASS_REGULAR_EXPRESSION "scene is valid")

# The distributed solvers (petsc_matrix_free, mumps) against the serial ones,
# at 1 and 2 ranks through scripts/mpirun-private (docs/parallel_pd.md).
if(OBM_HAVE_PETSC)
  add_executable(pd_distributed_tests pd_distributed_test.cpp)
  target_link_libraries(pd_distributed_tests PRIVATE pd_core GTest::gtest)
  set(PD_MPIRUN ${PROJECT_SOURCE_DIR}/scripts/mpirun-private)
  foreach(ranks 1 2)
    add_test(NAME PdDistributed.GoogleTestsOn${ranks}Ranks
             COMMAND ${PD_MPIRUN} -n ${ranks} $<TARGET_FILE:pd_distributed_tests>)
    set_tests_properties(PdDistributed.GoogleTestsOn${ranks}Ranks PROPERTIES TIMEOUT 300)
  endforeach()
endif()
