# Scene tests: the paper's experiments at test size, run as separate
# processes by scripts/obm over a private bus; each asserts measured numbers.
set(OBM_SCENE_CASES linear_patch traction_conversion prenotched_bar compact_tension
    quadratic_convergence swap_fe_fe prenotched_bar_optimum prenotched_bar_default linear_patch_lattice_fft
    linear_patch_rigid_motions run_outputs)
foreach(case ${OBM_SCENE_CASES})
  add_test(NAME scenes.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scene_cases.sh ${case})
  set_tests_properties(scenes.${case} PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()

# The C(T)'s minimizer by least squares: 11172 forward rounds and a QR of a
# 17787 x 11484 matrix, several minutes; label "acceptance", registered with
# -DOBM_ACCEPTANCE_TESTS=ON (ctest -L acceptance). The bar's is in the suite.
option(OBM_ACCEPTANCE_TESTS "register the slow C(T) minimizer test" OFF)
if(OBM_ACCEPTANCE_TESTS)
  add_test(NAME scenes.compact_tension_optimum
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scene_cases.sh compact_tension_optimum)
  set_tests_properties(scenes.compact_tension_optimum PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 1800 RUN_SERIAL TRUE LABELS acceptance)
endif()
