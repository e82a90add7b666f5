# obm_numerics: what both solvers share and a participant of the SDK
# does not need, so it is never installed: output files (HDF5 + XDMF), error
# norms, region selectors, and the CHOLMOD condition estimate (Eigen, CHOLMOD).
add_library(obm_numerics STATIC src/field_file.cpp src/norms.cpp src/selector.cpp src/blas_threads.cpp)
target_include_directories(obm_numerics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(obm_numerics PUBLIC obm_common Eigen3::Eigen obm_suitesparse PRIVATE obm_hdf5 ${CMAKE_DL_LIBS})

# obm_numerics_petsc: what both solvers' distributed paths share on PETSc
# (error codes, the MUMPS factorization); only built with PETSc.
if(TARGET obm::petsc)
  add_library(obm_numerics_petsc STATIC src/petsc.cpp)
  target_include_directories(obm_numerics_petsc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(obm_numerics_petsc PUBLIC obm_common obm::petsc)
endif()
