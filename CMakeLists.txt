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

# The library, one target per layer (docs/design.md, "Layers and their dependencies"): a layer links
# only the layers below it, and scripts/check_layers.py fails the tests when a header reaches higher.
function(formation_add_layer layer)
  file(GLOB sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${layer}/*.cpp)
  add_library(formation_${layer} ${sources})
  add_library(formation::${layer} ALIAS formation_${layer})
  target_include_directories(formation_${layer} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(formation_${layer} PUBLIC ${ARGN} PRIVATE $<BUILD_INTERFACE:formation_warnings>)
  set_target_properties(formation_${layer} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${layer})
endfunction()
formation_add_layer(core Eigen3::Eigen)
formation_add_layer(planning formation_core)
formation_add_layer(drive formation_core)
formation_add_layer(localization formation_core)
formation_add_layer(control formation_planning formation_localization)
formation_add_layer(sim formation_control formation_drive)
# The simulator steps large formations on a oneTBB task arena (every processor by default; --threads caps it).
find_package(TBB REQUIRED)
target_link_libraries(formation_sim PRIVATE TBB::tbb)
# The data-parallel kernels (docs/design.md, "The data-parallel core"): Highway's SIMD with run-time dispatch,
# private to the layers that run them (the World's, with Random123's Philox; the tracking law's; the arc step's
# and the pose filter's prediction), sharing src/core/lanes-inl.h. No target may fuse a*b + c in them, so that
# every instruction set gives the same bits.
find_package(hwy 1.0 REQUIRED)
find_path(FORMATION_RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
# HWY_TARGET_INCLUDE names a kernels' file from its own folder; the shared lanes are core/lanes-inl.h and
# core/arc_step-inl.h.
foreach(layer core localization control sim)
  target_link_libraries(formation_${layer} PRIVATE hwy::hwy)
  target_include_directories(formation_${layer} PRIVATE ${PROJECT_SOURCE_DIR}/src/${layer} ${PROJECT_SOURCE_DIR}/src)
endforeach()
target_include_directories(formation_sim SYSTEM PRIVATE ${FORMATION_RANDOM123_INCLUDE_DIR})
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/sim/world_kernels.cpp
                            ${PROJECT_SOURCE_DIR}/src/control/tracking_kernel.cpp
                            ${PROJECT_SOURCE_DIR}/src/core/arc_step.cpp
                            ${PROJECT_SOURCE_DIR}/src/localization/pose_ekf_kernel.cpp
                            ${PROJECT_SOURCE_DIR}/src/localization/uwb_kernel.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# A plan pass's tree frames are loops of square roots and selects that only vectorise when std::sqrt need not
# set errno and a select may evaluate both its sides (nothing reads errno or traps floating-point exceptions);
# the values are the same; and no a·b + c fused, so that they are on every instruction set its loops are cloned for.
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/planning/plan.cpp PROPERTIES COMPILE_OPTIONS
                            "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
# The UWB fix's residuals: their distances' loop vectorises only when std::sqrt need not set errno (nothing
# reads it); no a·b + c fused, so the bits are those of the scalar loop.
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/localization/uwb.cpp PROPERTIES COMPILE_OPTIONS
                            "-fno-math-errno;-ffp-contract=off")
set(FORMATION_LIBRARY_LAYERS core planning drive localization control sim)

# The whole library for users: every layer up to the simulator. Depends on Eigen, Highway and oneTBB.
add_library(formation INTERFACE)
add_library(formation::formation ALIAS formation)
target_link_libraries(formation INTERFACE formation_sim)
set_target_properties(formation PROPERTIES EXPORT_NAME formation)

if(FORMATION_BUILD_APPS)
  # Scenario files (YAML) and result files (JSON, CSV).
  file(GLOB FORMATION_IO_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/io/*.cpp)
  add_library(formation_io ${FORMATION_IO_SOURCES})
  add_library(formation::io ALIAS formation_io)
  target_link_libraries(formation_io PUBLIC formation nlohmann_json::nlohmann_json
                                     PRIVATE yaml-cpp $<BUILD_INTERFACE:formation_warnings>)
  set_target_properties(formation_io PROPERTIES EXPORT_NAME io POSITION_INDEPENDENT_CODE ON)

  add_subdirectory(report)

  # rosbag2 MCAP files (`--record`, docs/dds.md "Recording"; `localize --recording`): the MCAP writer and
  # reader, on Debian's libzstd for the chunks and zlib's CRC-32. Knows nothing of DDS.
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(FORMATION_ZSTD REQUIRED IMPORTED_TARGET libzstd)
  find_package(ZLIB REQUIRED)
  add_library(formation_record ${PROJECT_SOURCE_DIR}/src/record/mcap_writer.cpp
                               ${PROJECT_SOURCE_DIR}/src/record/mcap_reader.cpp)
  add_library(formation::record ALIAS formation_record)
  target_include_directories(formation_record PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
  target_link_libraries(formation_record PRIVATE PkgConfig::FORMATION_ZSTD ZLIB::ZLIB $<BUILD_INTERFACE:formation_warnings>)
  set_target_properties(formation_record PROPERTIES POSITION_INDEPENDENT_CODE ON)
  # `formation localize --recording` and formation.localize(recording=...) read recordings through io.
  target_link_libraries(formation_io PRIVATE formation_record)

  # The command's command line and commands, as a library: the command links it, and the command-line
  # fuzzer (tests/io/test_command_line_fuzz.cpp) parses with it without running anything.
  add_library(formation_command STATIC apps/formation_app.cpp)
  target_include_directories(formation_command PUBLIC ${PROJECT_SOURCE_DIR}/apps)
  target_link_libraries(formation_command PUBLIC formation formation_io formation_report CLI11::CLI11
                                          PRIVATE formation_warnings)
  add_executable(formation_cli apps/formation.cpp)
  target_link_libraries(formation_cli PRIVATE formation_command formation_warnings)
  set_target_properties(formation_cli PROPERTIES OUTPUT_NAME formation)

  # The distributed runtime over Cyclone DDS (docs/dds.md): built when Cyclone DDS is found.
  option(FORMATION_BUILD_DDS "Build the DDS runtime (formation node, formation launch) when Cyclone DDS is found" ON)
  if(FORMATION_BUILD_DDS)
    add_subdirectory(dds)
  endif()

  # The Python module (python/): built when Python's development files and pybind11 are found.
  option(FORMATION_BUILD_PYTHON "Build the Python module formation when Python and pybind11 are found" ON)
  if(FORMATION_BUILD_PYTHON)
    if(FORMATION_BUILD_TESTS)
      enable_testing()  # this directory is added before the top level enables testing
    endif()
    add_subdirectory(python)
  endif()
endif()

list(TRANSFORM FORMATION_LIBRARY_LAYERS PREPEND formation_ OUTPUT_VARIABLE FORMATION_LIBRARY_TARGETS)
install(TARGETS formation ${FORMATION_LIBRARY_TARGETS} EXPORT formationTargets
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

# Layer rules (scripts/check_layers.py) as CTest tests, and every public header compiled alone.
if(FORMATION_BUILD_TESTS)
  include(${PROJECT_SOURCE_DIR}/cmake/LayerChecks.cmake)
  foreach(layer IN LISTS FORMATION_LIBRARY_LAYERS ITEMS io report record)
    if(TARGET formation_${layer})
      formation_check_headers_alone(formation_${layer} ${layer})
    endif()
  endforeach()
  if(TARGET formation_dds)  # its headers with the generated message headers, private to formation_dds
    formation_check_headers_alone(formation_dds_with_messages dds)
  endif()
endif()
