# The coordinator's methods as objects: a method defined in this test file
# only, registered and run against two affine participants on an in-memory
# bus (no network), and the method tables of the scene.
add_executable(coordinator_method_tests coordinator_method_test.cpp)
target_link_libraries(coordinator_method_tests PRIVATE coordinator_core GTest::gtest_main)
target_include_directories(coordinator_method_tests PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src
                           ${PROJECT_BINARY_DIR}/protocol/lcmtypes ${PROJECT_SOURCE_DIR}/tests/participants)
gtest_discover_tests(coordinator_method_tests)
