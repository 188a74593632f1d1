cmake_minimum_required(VERSION 3.25)
project(formation VERSION 0.1.0 DESCRIPTION "Leader-follower formation control with UWB localization"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FORMATION_BUILD_TESTS "Build the unit tests" ON)
option(FORMATION_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(FORMATION_BUILD_APPS "Build the I/O library, the report and the formation command" ON)
option(FORMATION_DDS_RUNTIME_TESTS "Also run the multi-process DDS tests (docs/dds.md)" ON)
option(FORMATION_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Warnings are errors in the project's own code, never in the dependencies' headers.
add_library(formation_warnings INTERFACE)
target_compile_options(formation_warnings INTERFACE -Wall -Wextra -Wpedantic -Werror
  # GCC 12 reports -Wrestrict on std::string concatenation in optimised builds (GCC bug 105329).
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>)
if(FORMATION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Core library: the paper's math, the simulator's models and controllers. Depends on Eigen only.
file(GLOB FORMATION_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(formation ${FORMATION_CORE_SOURCES})
add_library(formation::formation ALIAS formation)
target_include_directories(formation PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(formation PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:formation_warnings>)
set_target_properties(formation PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME formation)

if(FORMATION_BUILD_APPS)
  # Scenario files (YAML) and result files (JSON, CSV).
  file(GLOB FORMATION_IO_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/io/*.cpp)
  add_library(formation_io ${FORMATION_IO_SOURCES})
  add_library(formation::io ALIAS formation_io)
  target_link_libraries(formation_io PUBLIC formation nlohmann_json::nlohmann_json
                                     PRIVATE yaml-cpp $<BUILD_INTERFACE:formation_warnings>)
  set_target_properties(formation_io PROPERTIES EXPORT_NAME io)

  add_subdirectory(report)

  add_executable(formation_cli apps/formation.cpp)
  target_link_libraries(formation_cli PRIVATE formation formation_io formation_report CLI11::CLI11
                                              formation_warnings)
  set_target_properties(formation_cli PROPERTIES OUTPUT_NAME formation)

  # The distributed runtime over Cyclone DDS (docs/dds.md): built when Cyclone DDS is found.
  option(FORMATION_BUILD_DDS "Build the DDS runtime (formation node, formation launch) when Cyclone DDS is found" ON)
  if(FORMATION_BUILD_DDS)
    add_subdirectory(dds)
  endif()
endif()

install(TARGETS formation EXPORT formationTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT formationTargets NAMESPACE formation:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/formation)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/formationConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/formationConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/formation)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/formationConfigVersion.cmake
                                 COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/formationConfig.cmake ${PROJECT_BINARY_DIR}/formationConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/formation)

if(FORMATION_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FORMATION_BUILD_BENCH)
  add_subdirectory(bench)
endif()
