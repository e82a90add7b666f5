# Scene tests (issue 5): the paper's experiments at test size, run as separate
# processes by scripts/obm over a private bus; each asserts measured numbers.
set(OBM_SCENE_CASES linear_patch traction_conversion)
foreach(case ${OBM_SCENE_CASES})
  add_test(NAME scenes.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scene_cases.sh ${case})
  set_tests_properties(scenes.${case} PROPERTIES
    ENVIRONMENT "OBM_BUILD_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()
