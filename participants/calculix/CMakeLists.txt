# ccx_participant: the local role played by CalculiX's ccx, driven through its
# input decks. calculix_core is what the program and the tests link.
add_library(calculix_core STATIC src/ccx_process.cpp src/deck.cpp src/results.cpp src/participant.cpp)
target_include_directories(calculix_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calculix_core PUBLIC fe_core obm_protocol)
target_compile_definitions(calculix_core PRIVATE OBM_VERSION="${PROJECT_VERSION}")

add_executable(ccx_participant main.cpp)
target_link_libraries(ccx_participant PRIVATE calculix_core)
