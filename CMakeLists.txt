cmake_minimum_required(VERSION 3.25)
project(obm_coupling VERSION 0.3.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

option(OBM_BUILD_TESTS "Build unit and integration tests" ON)

# The participant SDK (protocol/) installs as the CMake package obm
# (find_package(obm)) and as obm.pc; see "Writing your own participant" in README.md.
include(GNUInstallDirs)

# Dependencies, all from Debian's packages (scripts/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_library(FFTW3_OMP_LIBRARY fftw3_omp REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)
find_library(GMSH_LIBRARY gmsh REQUIRED)
find_library(MUPARSER_LIBRARY muparser REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(UMFPACK_LIBRARY umfpack REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_path(SUITESPARSE_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
# obm::lcm and obm::muparser, the same imported targets the installed package defines.
include(cmake/obmLinkDependencies.cmake)

# The distributed engine: PETSc (Debian's petsc-dev, on Open MPI, with hypre,
# MUMPS and PT-Scotch). The serial programs do not need it; with it, both
# solvers also run as MPI programs (docs/parallel.md). obm::petsc carries
# PETSc and MPI together.
option(OBM_WITH_PETSC "Build the MPI solvers on PETSc (when PETSc is found)" ON)
set(OBM_HAVE_PETSC OFF)
if(OBM_WITH_PETSC)
  pkg_check_modules(PETSC IMPORTED_TARGET petsc)
  find_package(MPI COMPONENTS C CXX)
  if(PETSC_FOUND AND MPI_FOUND)
    set(OBM_HAVE_PETSC ON)
    add_library(obm_petsc INTERFACE)
    target_link_libraries(obm_petsc INTERFACE PkgConfig::PETSC MPI::MPI_CXX)
    target_compile_definitions(obm_petsc INTERFACE OBM_HAVE_PETSC=1)
    add_library(obm::petsc ALIAS obm_petsc)
    message(STATUS "PETSc ${PETSC_VERSION}: building the MPI solvers")
  else()
    message(STATUS "PETSc or MPI not found: serial solvers only")
  endif()
endif()

add_library(obm_suitesparse INTERFACE)
target_include_directories(obm_suitesparse INTERFACE ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(obm_suitesparse INTERFACE ${CHOLMOD_LIBRARY} ${UMFPACK_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})

add_library(obm_hdf5 INTERFACE)
target_include_directories(obm_hdf5 INTERFACE ${HDF5_INCLUDE_DIRS})
target_link_libraries(obm_hdf5 INTERFACE ${HDF5_C_LIBRARIES})

add_subdirectory(protocol)
add_subdirectory(numerics)
add_subdirectory(coordinator)
add_subdirectory(pd_solver)
add_subdirectory(fe_solver)
# Participants that drive third-party solvers (docs/calculix.md).
add_subdirectory(participants/calculix)

if(OBM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
