# Scene tests: the paper's experiments at test size, run as separate
# processes by scripts/obm over a private bus; each asserts measured numbers.
set(OBM_SCENE_CASES linear_patch traction_conversion prenotched_bar compact_tension
    quadratic_convergence swap_fe_fe prenotched_bar_optimum prenotched_bar_default linear_patch_lattice_fft
    linear_patch_rigid_motions run_outputs plate_slit prenotched_bar_methods)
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

# What a new user meets first (check_cases.sh): every --help, and obm check
# refusing what a run would refuse, with the run's words. Seconds each.
set(OBM_CHECK_CASES help_obm help_obm_run help_obm_check help_pd_solver help_fe_solver help_coordinator
    unknown_option fe_hole bond_filter_outside local_bin_pd_solver eta_c_thin eta_c_narrow valid_scenes
    surface_thin surface_thick surface_thin_corrected)
foreach(case ${OBM_CHECK_CASES})
  add_test(NAME check.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_cases.sh ${case})
  set_tests_properties(check.${case} PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 120)
endforeach()
