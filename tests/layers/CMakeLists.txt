# The include layers of docs/layers.toml: the sources keep them, and the
# check finds an upward include (a tree made for the purpose).
add_test(NAME layers.include COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${PROJECT_SOURCE_DIR})
add_test(NAME layers.finds_an_upward_include COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/upward_include.sh
         ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py)
