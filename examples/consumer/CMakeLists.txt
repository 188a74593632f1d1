# A project that uses the installed library: find_package(formation), link formation::formation.
cmake_minimum_required(VERSION 3.25)
project(formation_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(formation REQUIRED)
add_executable(plan_default plan_default.cpp)
target_link_libraries(plan_default PRIVATE formation::formation)
