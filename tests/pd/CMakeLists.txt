# PD unit tests (pd_core only; no bus needed).
add_executable(pd_tests pd_operator_test.cpp pd_surface_test.cpp pd_solver_test.cpp pd_scene_test.cpp pd_mesh_test.cpp
                        pd_reference_test.cpp pd_field_evaluation_test.cpp pd_lattice_test.cpp
                        pd_influence_test.cpp pd_solver_path_test.cpp pd_solver_auto_test.cpp
                        pd_bond_failure_test.cpp pd_crack_growth_test.cpp)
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
# at 1 and 2 ranks through scripts/mpirun-private (docs/parallel.md).
if(OBM_HAVE_PETSC)
  add_executable(pd_distributed_tests pd_distributed_test.cpp)
  target_link_libraries(pd_distributed_tests PRIVATE pd_core obm_numerics_petsc GTest::gtest)
  set(PD_MPIRUN ${PROJECT_SOURCE_DIR}/scripts/mpirun-private)
  foreach(ranks 1 2)
    add_test(NAME PdDistributed.GoogleTestsOn${ranks}Ranks
             COMMAND ${PD_MPIRUN} -n ${ranks} $<TARGET_FILE:pd_distributed_tests>)
    set_tests_properties(PdDistributed.GoogleTestsOn${ranks}Ranks PROPERTIES TIMEOUT 300)
  endforeach()
endif()

# The program under mpirun: the patch scene solves to round-off with the
# distributed solvers; the PD side of the prenotched bar (pd_whole_bar.toml)
# matches the serial direct run to 1e-10 relative at 2 and 3 ranks
# (pd.reference = the serial run's pd_solution.h5).
if(OBM_HAVE_PETSC)
  set(PD_MPI_DIR ${CMAKE_CURRENT_BINARY_DIR}/mpi)
  file(READ ${PROJECT_SOURCE_DIR}/configs/pd_standalone_patch.toml patch_scene)
  foreach(solver petsc_matrix_free mumps)
    string(REPLACE "solver = \"direct\"" "solver = \"${solver}\"\ncg_tolerance = 1e-13" scene "${patch_scene}")
    file(WRITE ${PD_MPI_DIR}/patch_${solver}.toml "${scene}")
  endforeach()
  foreach(case "petsc_matrix_free;1" "petsc_matrix_free;2" "mumps;2")
    list(GET case 0 solver)
    list(GET case 1 ranks)
    set(name PdSolverProgram.PatchScene_${solver}_On${ranks}Ranks)
    add_test(NAME ${name}
             COMMAND ${PD_MPIRUN} -n ${ranks} $<TARGET_FILE:pd_solver> standalone ${PD_MPI_DIR}/patch_${solver}.toml
                     --run-dir ${PD_MPI_DIR}/run_patch_${solver}_${ranks})
    set_tests_properties(${name} PROPERTIES PASS_REGULAR_EXPRESSION "error_l2_relative = [0-9.]+e-1[0-9]" TIMEOUT 300)
  endforeach()

  file(READ ${PROJECT_SOURCE_DIR}/configs/pd_whole_bar.toml bar_scene)
  # The reference is the factor's answer: the direct path named, not the
  # default ("auto" takes CG for a standalone lattice).
  string(REPLACE "[pd]\n" "[pd]\nsolver = \"direct\"\n" bar_direct "${bar_scene}")
  file(WRITE ${PD_MPI_DIR}/bar_serial_direct.toml "${bar_direct}")
  add_test(NAME PdSolverProgram.WholeBarSerialDirect
           COMMAND pd_solver standalone ${PD_MPI_DIR}/bar_serial_direct.toml
                   --run-dir ${PD_MPI_DIR}/run_bar_serial)
  set_tests_properties(PdSolverProgram.WholeBarSerialDirect PROPERTIES FIXTURES_SETUP pd_bar_serial)
  foreach(case "petsc_matrix_free;2" "mumps;3")
    list(GET case 0 solver)
    list(GET case 1 ranks)
    string(REPLACE "[pd]\n"
           "[pd]\nsolver = \"${solver}\"\ncg_tolerance = 1e-13\nreference = \"${PD_MPI_DIR}/run_bar_serial/pd_solution.h5\"\n"
           scene "${bar_scene}")
    file(WRITE ${PD_MPI_DIR}/bar_${solver}.toml "${scene}")
    set(name PdSolverProgram.WholeBar_${solver}_On${ranks}RanksMatchesSerial)
    add_test(NAME ${name}
             COMMAND ${PD_MPIRUN} -n ${ranks} $<TARGET_FILE:pd_solver> standalone ${PD_MPI_DIR}/bar_${solver}.toml
                     --run-dir ${PD_MPI_DIR}/run_bar_${solver}_${ranks})
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED pd_bar_serial TIMEOUT 300
                         PASS_REGULAR_EXPRESSION "error_reference_l2_relative = [0-9.]+e-(1[1-9]|[2-9][0-9])")
  endforeach()

  add_test(NAME PdSolverProgram.SerialSolverUnderMpirunIsRefused
           COMMAND sh -c "${PD_MPIRUN} -n 2 $<TARGET_FILE:pd_solver> standalone ${PROJECT_SOURCE_DIR}/configs/pd_standalone_patch.toml --run-dir ${PD_MPI_DIR}/run_refused 2>&1; echo exit=$?")
  set_tests_properties(PdSolverProgram.SerialSolverUnderMpirunIsRefused PROPERTIES
                       PASS_REGULAR_EXPRESSION "pd.solver: the serial solvers.*under mpirun use.*exit=[1-9]")
endif()

# Crack growth in pure PD (configs/pd_dcb_growth.toml, docs/design.md §2.13):
# the crack grows in the run's steps; --resume of the finished run has
# nothing left to do; --resume of a folder without a checkpoint is refused.
set(PD_GROWTH_DIR ${CMAKE_CURRENT_BINARY_DIR}/run_dcb_growth)
add_test(NAME PdSolverProgram.DcbGrowthScene
         COMMAND sh -c "rm -rf ${PD_GROWTH_DIR} && $<TARGET_FILE:pd_solver> standalone ${PROJECT_SOURCE_DIR}/configs/pd_dcb_growth.toml --run-dir ${PD_GROWTH_DIR} 2>&1")
set_tests_properties(PdSolverProgram.DcbGrowthScene PROPERTIES FIXTURES_SETUP pd_dcb_growth
                     PASS_REGULAR_EXPRESSION "step 10/10: load factor 5, .*crack length [1-9][0-9.]*, .*crack growth: 10 steps")
add_test(NAME PdSolverProgram.DcbGrowthResumeOfAFinishedRun
         COMMAND pd_solver standalone ${PROJECT_SOURCE_DIR}/configs/pd_dcb_growth.toml --resume ${PD_GROWTH_DIR})
set_tests_properties(PdSolverProgram.DcbGrowthResumeOfAFinishedRun PROPERTIES FIXTURES_REQUIRED pd_dcb_growth
                     PASS_REGULAR_EXPRESSION "resuming .* after step 10 of 10.*all 10 steps are done")
add_test(NAME PdSolverProgram.ResumeWithoutCheckpointIsRefused
         COMMAND sh -c "$<TARGET_FILE:pd_solver> standalone ${PROJECT_SOURCE_DIR}/configs/pd_dcb_growth.toml --resume ${CMAKE_CURRENT_BINARY_DIR}/no_such_run 2>&1; echo exit=$?")
set_tests_properties(PdSolverProgram.ResumeWithoutCheckpointIsRefused PROPERTIES
                     PASS_REGULAR_EXPRESSION "growth_checkpoint.txt: no checkpoint to resume from.*exit=2")
# A run stopped after step 7 (the scene's path cut there: steps = 7,
# max_factor = 3.5 gives the same factors 0.5 k) and resumed with the whole
# path writes what the uninterrupted run wrote, digit for digit.
file(READ ${PROJECT_SOURCE_DIR}/configs/pd_dcb_growth.toml dcb_scene)
string(REPLACE "steps = 10\nmax_factor = 5.0" "steps = 7\nmax_factor = 3.5" dcb_first_steps "${dcb_scene}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/dcb_growth_first_7_steps.toml "${dcb_first_steps}")
set(PD_GROWTH_RESUMED_DIR ${CMAKE_CURRENT_BINARY_DIR}/run_dcb_growth_resumed)
add_test(NAME PdSolverProgram.DcbGrowthResumedEqualsUninterrupted
         COMMAND sh -c "rm -rf ${PD_GROWTH_RESUMED_DIR} &&
           $<TARGET_FILE:pd_solver> standalone ${CMAKE_CURRENT_BINARY_DIR}/dcb_growth_first_7_steps.toml --run-dir ${PD_GROWTH_RESUMED_DIR} &&
           $<TARGET_FILE:pd_solver> standalone ${PROJECT_SOURCE_DIR}/configs/pd_dcb_growth.toml --resume ${PD_GROWTH_RESUMED_DIR} &&
           cmp ${PD_GROWTH_RESUMED_DIR}/growth.csv ${PD_GROWTH_DIR}/growth.csv &&
           cmp ${PD_GROWTH_RESUMED_DIR}/growth_checkpoint.txt ${PD_GROWTH_DIR}/growth_checkpoint.txt && echo resumed run identical")
set_tests_properties(PdSolverProgram.DcbGrowthResumedEqualsUninterrupted PROPERTIES FIXTURES_REQUIRED pd_dcb_growth
                     PASS_REGULAR_EXPRESSION "resuming .* after step 7 of 10.*resumed run identical")
