# FE solver unit tests: elements, patch and convergence tests, adjoint, bad input.
foreach(name fe_element_test fe_mesh_test fe_solution_test fe_input_test fe_nonlocal_role_test fe_linear_solver_test
    fe_msh_file_test fe_quadratic_test)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE fe_core obm_hdf5 GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE OBM_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../configs")
  gtest_discover_tests(${name} PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning DISCOVERY_TIMEOUT 30)
endforeach()

# Writes meshes with gmsh itself, in every MSH format.
target_link_libraries(fe_msh_file_test PRIVATE ${GMSH_LIBRARY})
# Reads gmsh's own node tables of the quadratic elements.
target_link_libraries(fe_quadratic_test PRIVATE ${GMSH_LIBRARY})

# The distributed solvers (PETSc): GoogleTests on one rank and, through
# scripts/mpirun-private, on two; and fe_solver standalone under mpirun
# against the serial CHOLMOD solution of the same scene.
if(OBM_HAVE_PETSC)
  set(mpirun_private ${CMAKE_SOURCE_DIR}/scripts/mpirun-private)
  add_executable(fe_distributed_test fe_distributed_test.cpp)
  target_link_libraries(fe_distributed_test PRIVATE fe_core GTest::gtest)
  gtest_discover_tests(fe_distributed_test PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning DISCOVERY_TIMEOUT 30)
  add_test(NAME fe_distributed_test_2_ranks COMMAND ${mpirun_private} -n 2 $<TARGET_FILE:fe_distributed_test>)
  set_tests_properties(fe_distributed_test_2_ranks PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning TIMEOUT 300)

  add_executable(fe_solution_compare fe_solution_compare.cpp)
  target_link_libraries(fe_solution_compare PRIVATE obm_numerics)
  set(config_dir ${CMAKE_CURRENT_SOURCE_DIR}/../../configs)
  foreach(case "fe_standalone_bar;cg_amg;1" "fe_standalone_bar;cg_amg;2" "fe_standalone_bar;mumps;2"
      "linear_patch;cg_amg;1" "linear_patch;cg_amg;2" "linear_patch;mumps;1"
      "prenotched_bar;cg_amg;2" "prenotched_bar;mumps;2")
    list(GET case 0 scene)
    list(GET case 1 solver)
    list(GET case 2 ranks)
    set(name fe_parallel_${scene}_${solver}_${ranks}_ranks)
    add_test(NAME ${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fe_parallel_case.sh
      $<TARGET_FILE:fe_solver> $<TARGET_FILE:fe_solution_compare> ${mpirun_private}
      ${config_dir}/${scene}.toml ${solver} ${ranks} ${CMAKE_CURRENT_BINARY_DIR}/${name})
    set_tests_properties(${name} PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning TIMEOUT 300)
  endforeach()
endif()
