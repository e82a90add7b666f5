# The installed SDK from a solver author's side: install this build tree,
# build example_participant/ against the install alone, run it.
add_test(NAME sdk.out_of_tree COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree.sh)
set_tests_properties(sdk.out_of_tree PROPERTIES
  ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR};OBM_CXX_COMPILER=${CMAKE_CXX_COMPILER};OBM_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}"
  TIMEOUT 300)
