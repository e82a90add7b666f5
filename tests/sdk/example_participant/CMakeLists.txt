# A coupling participant built against the installed SDK, nothing else:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<where the SDK was installed>
#   cmake --build build
cmake_minimum_required(VERSION 3.25)
project(spring_chain LANGUAGES CXX)

find_package(obm 0.1 REQUIRED)

add_executable(spring_chain main.cpp)
target_link_libraries(spring_chain PRIVATE obm::protocol)
