# Integration tests: the real programs over a private bus (scripts/obm).
set(OBM_FRAMEWORK_CASES exact_optimum cgls lbfgs budget_exhausted lossy_bus participant_killed wrong_version foreign_run_id
    wrong_control_count non_finite derivative_free no_adjoint_fallback gradient_check bad_scenes method_tables
    least_squares least_squares_nonlinear inexact_solves)
foreach(case ${OBM_FRAMEWORK_CASES})
  add_test(NAME framework.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/framework_cases.sh ${case})
  set_tests_properties(framework.${case} PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 150)
endforeach()

add_executable(wire_tests wire_test.cpp)
target_link_libraries(wire_tests PRIVATE obm_protocol GTest::gtest_main)
# These unit tests look inside protocol/: the wire format and its decoder.
target_include_directories(wire_tests PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src
                           ${PROJECT_BINARY_DIR}/protocol/lcmtypes)
gtest_discover_tests(wire_tests)
target_compile_definitions(wire_tests PRIVATE OBM_LCM_SCHEMA="${PROJECT_SOURCE_DIR}/protocol/lcm/obm_messages.lcm")

# The participant's server and the coordinator's link against each other on
# an in-memory bus: no network.
add_executable(protocol_link_tests protocol_link_test.cpp)
target_link_libraries(protocol_link_tests PRIVATE obm_protocol GTest::gtest_main)
target_include_directories(protocol_link_tests PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src
                           ${PROJECT_BINARY_DIR}/protocol/lcmtypes ${PROJECT_SOURCE_DIR}/tests/participants)
target_compile_definitions(protocol_link_tests PRIVATE OBM_FRAMEWORK_SCENE="${CMAKE_CURRENT_SOURCE_DIR}/affine.toml")
gtest_discover_tests(protocol_link_tests)

# The coordinator's --log-level: warning leaves a valid check silent (the exit
# status is the verdict); an unknown level is refused naming the option.
add_test(NAME CoordinatorProgram.LogLevelWarningSilencesInfoLines
         COMMAND sh -c "out=$($<TARGET_FILE:coordinator> check ${CMAKE_CURRENT_SOURCE_DIR}/affine.toml --log-level warning 2>&1); echo \"exit=$? output=[$out]\"")
set_tests_properties(CoordinatorProgram.LogLevelWarningSilencesInfoLines PROPERTIES
                     PASS_REGULAR_EXPRESSION "^exit=0 output=\\[\\]")
add_test(NAME CoordinatorProgram.UnknownLogLevelIsRefusedNamingTheOption
         COMMAND sh -c "$<TARGET_FILE:coordinator> check ${CMAKE_CURRENT_SOURCE_DIR}/affine.toml --log-level loud 2>&1; echo exit=$?")
set_tests_properties(CoordinatorProgram.UnknownLogLevelIsRefusedNamingTheOption PROPERTIES
                     PASS_REGULAR_EXPRESSION "coordinator: error: --log-level must be error or warning or info or debug, got 'loud'.*exit=2")

# A participant spread over ranks: the follower protocol on ranks that are threads.
add_executable(ranks_tests ranks_test.cpp)
target_link_libraries(ranks_tests PRIVATE obm_protocol GTest::gtest_main)
target_include_directories(ranks_tests PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)
target_compile_definitions(ranks_tests PRIVATE OBM_FRAMEWORK_SCENE="${CMAKE_CURRENT_SOURCE_DIR}/affine.toml")
gtest_discover_tests(ranks_tests)

# Solvers under mpirun (scripts/obm --np-nonlocal / --np-local).
if(TARGET parallel_affine_participant)
  foreach(case same_optimum_1_and_2_ranks scene_keys rank_killed rank_error rank0_error)
    add_test(NAME parallel.${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/parallel_cases.sh ${case})
    set_tests_properties(parallel.${case} PROPERTIES ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 150)
  endforeach()
endif()

# Several hosts, simulated: two network namespaces joined by a veth pair, the
# bus and the local solver's ranks across them (root only; skipped otherwise).
if(TARGET parallel_affine_participant)
  add_test(NAME parallel.two_hosts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/two_hosts.sh)
  set_tests_properties(parallel.two_hosts PROPERTIES ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 200
                       SKIP_RETURN_CODE 77)
  if(OBM_HAVE_PETSC)
    add_test(NAME parallel.two_hosts_solvers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/two_hosts.sh solvers)
    set_tests_properties(parallel.two_hosts_solvers PROPERTIES ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}"
                         TIMEOUT 200 SKIP_RETURN_CODE 77)
  endif()
endif()

# The real solvers under mpirun in coupled runs, against the serial run of the
# same scene: fields to 1e-10 (the bar stopped after 25 evaluations; see the
# script's header for why).
if(OBM_HAVE_PETSC)
  # The bar with CG on both sides (CG to 1e-14, 45 s) is measured by hand
  # (docs/parallel.md); the patch covers those solvers coupled in the suite.
  foreach(spec "linear_patch;1;mumps;mumps" "linear_patch;2;petsc_matrix_free;cg_amg"
               "prenotched_bar;2;mumps;mumps;25")
    list(GET spec 0 scene)
    list(GET spec 1 ranks)
    list(GET spec 2 pd)
    list(GET spec 3 fe)
    add_test(NAME parallel.coupled_${scene}_${pd}_${fe}_${ranks}_ranks
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/coupled_ranks_cases.sh ${spec})
    set_tests_properties(parallel.coupled_${scene}_${pd}_${fe}_${ranks}_ranks PROPERTIES
                         ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 300)
  endforeach()
  add_test(NAME parallel.serial_pd_solver_on_ranks_refused
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/coupled_ranks_cases.sh serial_pd_solver_on_ranks)
  set_tests_properties(parallel.serial_pd_solver_on_ranks_refused PROPERTIES
                       ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 150)
endif()
