find_package(GTest REQUIRED)
include(GoogleTest)

# Messages, conversions and validation: no DDS traffic between processes.
add_executable(test_dds_messages test_dds_messages.cpp test_dds_definitions.cpp test_dds_link.cpp)
target_link_libraries(test_dds_messages PRIVATE formation_dds_with_messages GTest::gtest formation_warnings)
# The type hashes are also checked against tests/type_hash_reference.py, run by python3.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
target_compile_definitions(test_dds_messages PRIVATE FORMATION_PYTHON3="${Python3_EXECUTABLE}"
                                                     FORMATION_DDS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/dds")
gtest_discover_tests(test_dds_messages DISCOVERY_TIMEOUT 60)

# The recording (--record): its bytes against the wire's, its budget; then the files of `formation run
# --record` and of `formation launch --record` (default scenario) read back by the npm reader
# tests/record/check_mcap.mjs (installed by scripts/install-deps.sh).
add_executable(test_recording test_recording.cpp)
target_link_libraries(test_recording PRIVATE formation_dds_with_messages GTest::gtest_main formation_warnings)
target_include_directories(test_recording PRIVATE ${PROJECT_SOURCE_DIR}/tests)
gtest_discover_tests(test_recording DISCOVERY_TIMEOUT 60 PROPERTIES RESOURCE_LOCK formation_record_domain)
if(FORMATION_DDS_RUNTIME_TESTS AND FORMATION_NODE_EXECUTABLE)
  add_test(NAME record_run_and_launch
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/record/test_record.sh $<TARGET_FILE:formation_cli>
                   ${FORMATION_NODE_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/record/check_mcap.mjs
                   ${CMAKE_CURRENT_BINARY_DIR}/record)
  set_tests_properties(record_run_and_launch PROPERTIES TIMEOUT 900 LABELS dds
                       RESOURCE_LOCK "formation_dds_runtime;formation_record_domain")
endif()
# scripts/recording_preview.mjs (the README's picture of a recording) on a 30 s `run --record`, its page
# checked against the run's robots.csv: one process, no DDS traffic.
if(FORMATION_NODE_EXECUTABLE)
  add_test(NAME record_preview
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/record/test_preview.sh $<TARGET_FILE:formation_cli>
                   ${FORMATION_NODE_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/record_preview)
  set_tests_properties(record_preview PROPERTIES TIMEOUT 120)
endif()

# The formation as separate processes on loopback (point 5 of docs/dds.md): each case starts its
# processes (the `formation` binary, ddsperf) on a DDS domain of its own and ends every one of them.
# They run one at a time (RESOURCE_LOCK): each starts four or more processes. -DFORMATION_DDS_RUNTIME_TESTS=OFF
# leaves them out.
if(FORMATION_DDS_RUNTIME_TESTS)
  find_program(FORMATION_DDSPERF ddsperf)
  if(NOT FORMATION_DDSPERF)
    set(FORMATION_DDSPERF "")
  endif()
  add_executable(test_dds_runtime test_dds_runtime.cpp)
  target_link_libraries(test_dds_runtime PRIVATE formation_dds_with_messages GTest::gtest formation_warnings)
  add_dependencies(test_dds_runtime formation_cli)
  target_compile_definitions(test_dds_runtime PRIVATE
    FORMATION_EXECUTABLE="$<TARGET_FILE:formation_cli>"
    FORMATION_DDSPERF="${FORMATION_DDSPERF}"
    FORMATION_DDS_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  gtest_discover_tests(test_dds_runtime DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 900 RESOURCE_LOCK formation_dds_runtime LABELS dds)
endif()

# The cross-vendor tests (docs/dds.md, "Networks"): stand-ins for ROS 2 nodes with no configuration
# (Fast DDS as rmw_fastrtps sets it up: dds/fastdds, built when Fast DDS is installed; Cyclone DDS on
# its defaults) against the formation on --network loopback and host. Each case runs in a network
# namespace of its own (in_netns.sh; skipped when none can be made), one at a time like the others.
if(FORMATION_DDS_RUNTIME_TESTS)
  add_executable(test_dds_interop test_dds_interop.cpp)
  target_link_libraries(test_dds_interop PRIVATE formation_dds_with_messages GTest::gtest formation_warnings)
  add_dependencies(test_dds_interop formation_cli)
  target_compile_definitions(test_dds_interop PRIVATE
    FORMATION_EXECUTABLE="$<TARGET_FILE:formation_cli>"
    FORMATION_DDS_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    FORMATION_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
  set(interop_cases CycloneDefaultsMatchOnHost LockStepOverMulticastLoopbackMatchesTheSimulator
                   FollowersSharingAProcessMatchTheSimulator AChainInOneProcessMatchesTheSimulator)
  if(TARGET formation_fastdds_peer)
    add_dependencies(test_dds_interop formation_fastdds_peer)
    target_compile_definitions(test_dds_interop PRIVATE FORMATION_FASTDDS_PEER="$<TARGET_FILE:formation_fastdds_peer>")
    foreach(mode Loopback Host)
      list(APPEND interop_cases FastDdsDefaultsMatchOn${mode} FastDdsHumbleLocalhostOnlyMatchesOn${mode}
                                FastDdsJazzyLocalhostRangeMatchesOn${mode})
    endforeach()
  endif()
  foreach(case IN LISTS interop_cases)
    add_test(NAME DdsInterop.${case}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh $<TARGET_FILE:test_dds_interop> --gtest_filter=DdsInterop.${case})
    set_tests_properties(DdsInterop.${case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
                         RESOURCE_LOCK formation_dds_runtime LABELS dds)
  endforeach()
  # Over Cyclone's shared memory, beside an iceoryx RouDi of its own (with_roudi.sh; skipped without iox-roudi).
  add_test(NAME DdsInterop.LockStepOverSharedMemoryMatchesTheSimulator
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/in_netns.sh ${CMAKE_CURRENT_SOURCE_DIR}/with_roudi.sh
                   ${PROJECT_SOURCE_DIR}/config/iceoryx-roudi.toml $<TARGET_FILE:test_dds_interop>
                   --gtest_filter=DdsInterop.LockStepOverSharedMemoryMatchesTheSimulator)
  set_tests_properties(DdsInterop.LockStepOverSharedMemoryMatchesTheSimulator PROPERTIES SKIP_RETURN_CODE 77
                       TIMEOUT 300 RESOURCE_LOCK formation_dds_runtime LABELS dds)
endif()
