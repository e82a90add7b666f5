# fe_solver: the local (FE) participant. fe_core is what the program, the
# benchmark and the tests link; main.cpp stays thin.
add_library(fe_core STATIC
  src/mesh.cpp src/element.cpp src/region.cpp src/locator.cpp src/problem.cpp
  src/linear_solver.cpp src/output.cpp src/participant.cpp src/parallel.cpp src/distributed_problem.cpp)
target_include_directories(fe_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_link_libraries(fe_core PUBLIC obm_common Eigen3::Eigen obm_suitesparse
  PRIVATE obm_numerics ${GMSH_LIBRARY} obm_hdf5)

target_link_libraries(fe_core PUBLIC obm_protocol)
target_compile_definitions(fe_core PRIVATE OBM_VERSION="${PROJECT_VERSION}")  # announced in the hello
# The distributed solvers ([fe] solver = "cg_amg" or "mumps") when PETSc is there.
if(OBM_HAVE_PETSC)
  target_link_libraries(fe_core PUBLIC obm::petsc PRIVATE obm_numerics_petsc)
endif()
add_executable(fe_solver main.cpp)
target_link_libraries(fe_solver PRIVATE fe_core obm_numerics)

add_executable(fe_benchmark benchmark.cpp)
target_link_libraries(fe_benchmark PRIVATE fe_core)
