find_package(LAPACK REQUIRED)  # dgelsy for method = least_squares (OpenBLAS's when installed)
add_library(coordinator_core STATIC src/settings.cpp src/coupling_problem.cpp src/recorder.cpp src/method.cpp
            src/subspace.cpp src/cgls.cpp src/lbfgs.cpp src/least_squares.cpp)
target_include_directories(coordinator_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(coordinator_core PUBLIC obm_protocol NLopt::nlopt Eigen3::Eigen LAPACK::LAPACK)

add_executable(coordinator main.cpp)
target_link_libraries(coordinator PRIVATE coordinator_core)
