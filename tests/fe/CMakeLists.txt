# FE solver unit tests: elements, patch and convergence tests, adjoint, bad input.
foreach(name fe_element_test fe_mesh_test fe_solution_test fe_input_test fe_nonlocal_role_test
    fe_msh_file_test)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE fe_core obm_hdf5 GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE OBM_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../configs")
  gtest_discover_tests(${name} PROPERTIES ENVIRONMENT OBM_LOG_LEVEL=warning DISCOVERY_TIMEOUT 30)
endforeach()

# Writes meshes with gmsh itself, in every MSH format.
target_link_libraries(fe_msh_file_test PRIVATE ${GMSH_LIBRARY})
