# The generated key reference (docs/scene_keys.md) is what the programs read:
# a key added in code and not in the page, or one no longer read, fails it.
add_test(NAME docs.scene_keys COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/scene_keys.py
         --build ${CMAKE_BINARY_DIR} --check)
set_tests_properties(docs.scene_keys PROPERTIES TIMEOUT 600)
# The notes the page is made from come from the code's own reads: the
# coordinator's check of a scene without [coordinator] notes its budget with
# the default the code has.
add_test(NAME docs.scene_keys_notes COMMAND bash -c "
  out=$(mktemp) && trap 'rm -f $out' EXIT &&
  OBM_SCENE_KEYS_FILE=$out $<TARGET_FILE:coordinator> check ${PROJECT_SOURCE_DIR}/tests/framework/affine.toml >/dev/null &&
  grep -P '^coordinator\\tmax_evaluations\\tinteger > 0\\toptional\\t' $out &&
  grep -P '^coordinator.lbfgs\\tmemory\\tinteger > 0\\toptional\\t20\\t' $out")
