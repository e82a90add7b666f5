# obm_solver_support: code both solvers share that is not part of the
# participant SDK (it needs Eigen and CHOLMOD, which the SDK does not link),
# so it is never installed. Headers only today; a source file added under
# src/ turns it into a static library with the same interface.
file(GLOB OBM_SOLVER_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(OBM_SOLVER_SUPPORT_SOURCES)
  add_library(obm_solver_support STATIC ${OBM_SOLVER_SUPPORT_SOURCES})
  set(OBM_SOLVER_SUPPORT_SCOPE PUBLIC)
else()
  add_library(obm_solver_support INTERFACE)
  set(OBM_SOLVER_SUPPORT_SCOPE INTERFACE)
endif()
target_include_directories(obm_solver_support ${OBM_SOLVER_SUPPORT_SCOPE} ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(obm_solver_support ${OBM_SOLVER_SUPPORT_SCOPE} Eigen3::Eigen obm_suitesparse)
