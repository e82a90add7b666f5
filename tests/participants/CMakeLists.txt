add_executable(affine_participant affine_participant.cpp)
target_link_libraries(affine_participant PRIVATE obm_protocol Eigen3::Eigen)

# Compares a run's controls.txt with the closed-form optimum of the scene.
add_executable(affine_optimum affine_optimum.cpp)
target_link_libraries(affine_optimum PRIVATE obm_common Eigen3::Eigen)

# The affine participant spread over MPI ranks (collective forward and
# adjoint), for the launcher's mpirun runs.
if(TARGET MPI::MPI_CXX)
  add_executable(parallel_affine_participant parallel_affine_participant.cpp)
  target_link_libraries(parallel_affine_participant PRIVATE obm_protocol Eigen3::Eigen MPI::MPI_CXX)
endif()
