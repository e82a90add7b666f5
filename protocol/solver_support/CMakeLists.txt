# obm_solver_support: what both solvers share and a participant of the SDK does
# not need: output files (HDF5 + XDMF), error norms, region selectors.
add_library(obm_solver_support STATIC src/field_file.cpp src/norms.cpp src/selector.cpp)
target_include_directories(obm_solver_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(obm_solver_support PUBLIC obm_common PRIVATE obm_hdf5)
