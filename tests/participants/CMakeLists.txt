add_executable(affine_participant affine_participant.cpp)
target_link_libraries(affine_participant PRIVATE obm_protocol Eigen3::Eigen)

# Compares a run's controls.txt with the closed-form optimum of the scene.
add_executable(affine_optimum affine_optimum.cpp)
target_link_libraries(affine_optimum PRIVATE obm_common Eigen3::Eigen)
