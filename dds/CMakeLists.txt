# The distributed runtime over Eclipse Cyclone DDS (docs/dds.md): ROS 2 message types as IDL, the
# world/leader/follower processes, `formation node` and `formation launch`, their tests and the
# latency benchmark. Built only when Cyclone DDS is found (scripts/install-deps.sh installs it).
find_package(CycloneDDS QUIET)
if(NOT CycloneDDS_FOUND)
  message(STATUS "formation: Cyclone DDS not found: the DDS runtime (formation node/launch) is not built")
  return()
endif()
message(STATUS "formation: Cyclone DDS ${CycloneDDS_VERSION}: building the DDS runtime")
enable_language(C)

# ROS 2 types in rmw_cyclonedds's layout (module <pkg>::msg::dds_, type <Name>_, @final, no key) and the
# project's formation_msgs. The generated C is compiled apart, without the project's -Werror.
set(FORMATION_IDL_DIR ${CMAKE_CURRENT_SOURCE_DIR}/idl)
idlc_generate(TARGET formation_dds_idl
              FILES ${FORMATION_IDL_DIR}/builtin_interfaces.idl ${FORMATION_IDL_DIR}/std_msgs.idl
                    ${FORMATION_IDL_DIR}/geometry_msgs.idl ${FORMATION_IDL_DIR}/nav_msgs.idl
                    ${FORMATION_IDL_DIR}/sensor_msgs.idl ${FORMATION_IDL_DIR}/rosgraph_msgs.idl
                    ${FORMATION_IDL_DIR}/formation_msgs.idl
              INCLUDES ${FORMATION_IDL_DIR}
              DEFAULT_EXTENSIBILITY final)
add_library(formation_dds_msgs STATIC)
target_link_libraries(formation_dds_msgs PRIVATE formation_dds_idl)
target_link_libraries(formation_dds_msgs PUBLIC CycloneDDS::ddsc)
# The generated headers are included as system headers: their style is idlc's, not the project's.
target_include_directories(formation_dds_msgs SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(formation_dds_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB FORMATION_DDS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/dds/*.cpp)
add_library(formation_dds ${FORMATION_DDS_SOURCES})
add_library(formation::dds ALIAS formation_dds)
target_link_libraries(formation_dds PUBLIC formation formation_io formation_dds_msgs CycloneDDS::ddsc CLI11::CLI11
                                    PRIVATE $<BUILD_INTERFACE:formation_warnings>)
target_compile_definitions(formation_dds PRIVATE
  FORMATION_DDS_CONFIG_SOURCE="${PROJECT_SOURCE_DIR}/config/cyclonedds-loopback.xml"
  FORMATION_DDS_CONFIG_INSTALLED="${CMAKE_INSTALL_FULL_DATADIR}/formation/cyclonedds-loopback.xml")
if(TARGET formation_report)  # the world writes report.html as `formation run` does
  target_link_libraries(formation_dds PRIVATE formation_report)
  target_compile_definitions(formation_dds PRIVATE FORMATION_DDS_HAVE_REPORT=1)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/config/cyclonedds-loopback.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/formation)

# `formation node` and `formation launch`.
target_link_libraries(formation_cli PRIVATE formation_dds)
target_compile_definitions(formation_cli PRIVATE FORMATION_HAVE_DDS=1)

if(FORMATION_BUILD_TESTS)
  enable_testing()  # this directory is added before the top level enables testing
  add_subdirectory(tests)
endif()
if(FORMATION_BUILD_BENCH)
  # Not a test: latency from a leader's state to its followers' commands (bench/bench_dds_latency.cpp).
  add_executable(bench_dds_latency ${PROJECT_SOURCE_DIR}/bench/bench_dds_latency.cpp)
  target_link_libraries(bench_dds_latency PRIVATE formation_dds formation_warnings)
  add_dependencies(bench_dds_latency formation_cli)
  target_compile_definitions(bench_dds_latency PRIVATE FORMATION_EXECUTABLE="$<TARGET_FILE:formation_cli>")
endif()
