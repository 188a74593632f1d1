# The Fast DDS side of the cross-vendor tests (dds/tests/test_dds_interop.cpp): ros2_peer.cpp against
# Debian's Fast DDS (libfastrtps-dev, libfastcdr-dev), with the ROS 2 types that fastddsgen generates
# at build time from the same dds/idl/*.idl that the runtime uses (fastddsgen 2.3 accepts them as they
# are: modules, @final, typedef'd arrays, constants modules, #include). Only the files the peer needs:
# nav_msgs, rosgraph_msgs, formation_msgs (RobotStatus) and what they include. Left out, and said so, when any of the three is missing.
find_package(fastrtps QUIET)
find_package(fastcdr QUIET)
find_program(FORMATION_FASTDDSGEN fastddsgen)
if(NOT fastrtps_FOUND OR NOT fastcdr_FOUND OR NOT FORMATION_FASTDDSGEN)
  message(STATUS "formation: Fast DDS (libfastrtps-dev, libfastcdr-dev, fastddsgen) not found: "
                 "the cross-vendor test with Fast DDS is not built")
  return()
endif()
message(STATUS "formation: Fast DDS ${fastrtps_VERSION}: building the cross-vendor test's Fast DDS peer")

set(idl_dir ${PROJECT_SOURCE_DIR}/dds/idl)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(idl_names builtin_interfaces std_msgs geometry_msgs nav_msgs rosgraph_msgs formation_msgs)
set(idl_files)
set(gen_sources)
foreach(name IN LISTS idl_names)
  list(APPEND idl_files ${idl_dir}/${name}.idl)
  list(APPEND gen_sources ${gen_dir}/${name}.cxx ${gen_dir}/${name}PubSubTypes.cxx)
endforeach()
# fastddsgen writes every included file's sources too, so one run for the three top-level files.
add_custom_command(OUTPUT ${gen_sources}
                   COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
                   COMMAND ${FORMATION_FASTDDSGEN} -replace -d ${gen_dir} -I ${idl_dir}
                           ${idl_dir}/nav_msgs.idl ${idl_dir}/rosgraph_msgs.idl ${idl_dir}/formation_msgs.idl
                   DEPENDS ${idl_files}
                   COMMENT "fastddsgen: ROS 2 message types for the Fast DDS peer"
                   VERBATIM)
# The generated code is fastddsgen's style, compiled without the project's warnings.
add_library(formation_fastdds_types STATIC ${gen_sources})
target_include_directories(formation_fastdds_types SYSTEM PUBLIC ${gen_dir})
target_link_libraries(formation_fastdds_types PUBLIC fastrtps fastcdr)

add_executable(formation_fastdds_peer ros2_peer.cpp)
target_link_libraries(formation_fastdds_peer PRIVATE formation_fastdds_types formation_warnings)
