# pd_solver/: the peridynamic participant.
#   pd_core       discretization, families, LPS operator, solver, output (what tests link)
#   pd_participant the obm::sdk::Participant implementation
#   pd_solver     thin main
#   pd_benchmark  timing/memory study, not part of the test suite
file(GLOB PD_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(pd_core STATIC ${PD_CORE_SOURCES})
target_include_directories(pd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                   PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_link_libraries(pd_core PUBLIC obm_common Eigen3::Eigen obm_suitesparse obm_hdf5 OpenMP::OpenMP_CXX
                              PRIVATE obm_numerics ${GMSH_LIBRARY} ${FFTW3_OMP_LIBRARY} PkgConfig::FFTW3)

add_executable(pd_benchmark benchmark/pd_benchmark.cpp)
target_link_libraries(pd_benchmark PRIVATE pd_core)

add_library(pd_participant STATIC participant/pd_participant.cpp)
target_include_directories(pd_participant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/participant)
target_link_libraries(pd_participant PUBLIC pd_core obm_protocol)
target_compile_definitions(pd_participant PRIVATE OBM_VERSION="${PROJECT_VERSION}")  # announced in the hello
add_executable(pd_solver main.cpp)
target_link_libraries(pd_solver PRIVATE pd_participant obm_numerics)

# The distributed solvers (petsc_matrix_free, mumps; docs/parallel.md).
if(OBM_HAVE_PETSC)
  target_link_libraries(pd_core PUBLIC obm::petsc PRIVATE obm_numerics_petsc)
endif()
