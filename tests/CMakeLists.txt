find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per layer: test_<layer> holds every test file of tests/<layer>/ added here, so that a
# new file costs one compile, not also a link and a discovery run under the sanitizers. CTest still sees
# every GoogleTest case on its own, under its own name (Suite.Case), run in a process of its own.
# Adding a test file is one line: formation_add_test(<layer>/<file> [libraries]) for tests/<layer>/<file>.cpp,
# naming the libraries beyond `formation` that it needs. A layer's files are linked together: a file's
# helpers go in an anonymous namespace, and no TEST(Suite, Case) appears in two files of a layer.
function(formation_add_test file)
  cmake_path(GET file PARENT_PATH layer)
  if(NOT layer OR layer MATCHES "/")
    message(FATAL_ERROR "formation_add_test(${file}): expected <layer>/<file>, as in planning/test_path")
  endif()
  set_property(DIRECTORY APPEND PROPERTY FORMATION_TEST_LAYERS ${layer})
  set_property(DIRECTORY APPEND PROPERTY FORMATION_TEST_SOURCES_${layer} ${CMAKE_CURRENT_SOURCE_DIR}/${file}.cpp)
  set_property(DIRECTORY APPEND PROPERTY FORMATION_TEST_LIBRARIES_${layer} ${ARGN})
endfunction()

# Called once at the end of this file, after every formation_add_test.
function(formation_add_test_executables)
  get_property(layers DIRECTORY PROPERTY FORMATION_TEST_LAYERS)
  list(REMOVE_DUPLICATES layers)
  foreach(layer IN LISTS layers)
    get_property(sources DIRECTORY PROPERTY FORMATION_TEST_SOURCES_${layer})
    get_property(libraries DIRECTORY PROPERTY FORMATION_TEST_LIBRARIES_${layer})
    list(REMOVE_DUPLICATES libraries)
    add_executable(test_${layer} ${sources})
    target_link_libraries(test_${layer} PRIVATE formation GTest::gtest_main formation_warnings ${libraries})
    target_include_directories(test_${layer} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    # The repository's files (examples, docs, data) by an absolute path: __FILE__ is relative under ccache's base_dir.
    target_compile_definitions(test_${layer} PRIVATE FORMATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(test_${layer} DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()
cmake_language(DEFER CALL formation_add_test_executables)

formation_add_test(localization/test_uwb)
formation_add_test(localization/test_pose_ekf hwy::hwy)
formation_add_test(core/test_proximity)
formation_add_test(drive/test_motor)
formation_add_test(planning/test_path)
formation_add_test(drive/test_wheel_pid)
formation_add_test(planning/test_arc_length)
formation_add_test(planning/test_velocity_profile)
formation_add_test(drive/test_step_response)
formation_add_test(control/test_tracking hwy::hwy)
formation_add_test(control/test_robot_agent)
formation_add_test(control/test_open_loop_follower)
formation_add_test(control/test_pursuit)
formation_add_test(control/test_safety_filter)
formation_add_test(planning/test_plan_queries)
formation_add_test(sim/test_world_drive)
formation_add_test(sim/test_world_kernels hwy::hwy)
formation_add_test(localization/test_range_ekf)
formation_add_test(localization/test_uwb_errors)
formation_add_test(localization/test_uwb_batch hwy::hwy)
formation_add_test(planning/test_plan_work)
formation_add_test(planning/test_tree_frames)
formation_add_test(planning/test_route)
formation_add_test(sim/test_run_work)
if(TARGET formation_cli)
  formation_add_test(sim/test_simulator formation_io)
  formation_add_test(sim/test_run_scenarios formation_io)
  formation_add_test(sim/test_safety_runs formation_io)
  formation_add_test(io/test_scenario_file formation_io)
  formation_add_test(io/test_run_files formation_io)
  formation_add_test(sim/test_finite_outputs formation_io)
  formation_add_test(sim/test_streaming_run formation_io formation_report)
  formation_add_test(planning/test_parametric_paths formation_io)
  formation_add_test(planning/test_formations formation_io)
  formation_add_test(planning/test_time_scaling formation_io)
  formation_add_test(sim/test_tracking_laws formation_io formation_report)
  formation_add_test(io/test_obstacles_file formation_io)
  formation_add_test(io/test_reshape_file formation_io)
  formation_add_test(io/test_limits_before_planning formation_io)
  # The MCAP writer of `--record` against a minimal reader of the specification.
  formation_add_test(record/test_mcap_writer formation_record PkgConfig::FORMATION_ZSTD ZLIB::ZLIB)
  # The MCAP reader of `localize --recording` against the writer, and its refusals.
  formation_add_test(record/test_mcap_reader formation_record)
  # `formation localize`'s files, and the committed excerpt of the real UWB data set (tests/data/).
  formation_add_test(io/test_localize_files formation_io)
  # A robot's measurements read from a recording (`localize --recording`), its CDR decoded by hand.
  formation_add_test(io/test_recording_log formation_io formation_record)
  formation_add_test(sim/test_replay_run formation_io)
  # The seeded YAML mutator: 10^5 inputs to the loader, every 10th accepted one planned, in CI under the
  # sanitizers; FORMATION_FUZZ_INPUTS=10000000 build/tests/test_scenario_fuzz is the long run.
  # It also fuzzes the command line (io/test_command_line_fuzz.cpp, the parser of formation_command):
  # options_fuzz, 2·10^4 seeded command lines.
  add_executable(test_scenario_fuzz io/test_scenario_fuzz.cpp io/test_command_line_fuzz.cpp)
  target_link_libraries(test_scenario_fuzz PRIVATE formation formation_io formation_command GTest::gtest_main
                                                   formation_warnings)
  target_include_directories(test_scenario_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME scenario_fuzz COMMAND test_scenario_fuzz --gtest_filter=*ScenarioFuzz*)
  set_tests_properties(scenario_fuzz PROPERTIES ENVIRONMENT "FORMATION_FUZZ_INPUTS=100000;FORMATION_FUZZ_PLAN_EVERY=10"
                                                TIMEOUT 1800)
  add_test(NAME options_fuzz COMMAND test_scenario_fuzz --gtest_filter=OptionsFuzz.*)
  set_tests_properties(options_fuzz PROPERTIES ENVIRONMENT "FORMATION_OPTIONS_FUZZ_INPUTS=20000" TIMEOUT 600)
  add_test(NAME cli_plan COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_plan_cli.sh $<TARGET_FILE:formation_cli>)
  add_test(NAME cli_outputs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_outputs_cli.sh $<TARGET_FILE:formation_cli>)
  add_test(NAME cli_run_deterministic COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_run_cli.sh $<TARGET_FILE:formation_cli>)
  add_test(NAME cli_options COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_options_cli.sh $<TARGET_FILE:formation_cli>)
  # Signals mid-run and resource limits; the launch part on a domain of its own, one DDS test at a time.
  add_test(NAME cli_signals COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_signals_cli.sh $<TARGET_FILE:formation_cli>)
  set_tests_properties(cli_signals PROPERTIES ENVIRONMENT "FORMATION_TEST_DOMAIN=225" TIMEOUT 900
                                              RESOURCE_LOCK formation_dds_runtime)
  add_test(NAME cli_localize COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_localize_cli.sh
                                     $<TARGET_FILE:formation_cli> ${PROJECT_SOURCE_DIR})
  # Work the budget bounds: refused from the inputs before the work, nothing left on disk.
  add_test(NAME cli_budget COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_budget_cli.sh $<TARGET_FILE:formation_cli>)
endif()

if(TARGET formation_cli AND FORMATION_NODE_EXECUTABLE)
  add_test(NAME report_browser_real_run
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_report_browser.sh $<TARGET_FILE:formation_cli>
                   ${FORMATION_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report/check_report.mjs
                   ${CMAKE_CURRENT_BINARY_DIR}/report-real)
  set_tests_properties(report_browser_real_run PROPERTIES TIMEOUT 600)
endif()
formation_add_test(planning/test_plan)
formation_add_test(planning/test_obstacles)
formation_add_test(planning/test_reshape)

# The installed package: a separate CMake project (examples/consumer) finds it and plans with it, built
# with the sanitizers when the library is.
set(FORMATION_CONSUMER_FLAGS "")
if(FORMATION_SANITIZE)
  set(FORMATION_CONSUMER_FLAGS "-fsanitize=address,undefined")
endif()
add_test(NAME install_consumer
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_install_consumer.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/consumer)
set_tests_properties(install_consumer PROPERTIES ENVIRONMENT "CONSUMER_CXX_FLAGS=${FORMATION_CONSUMER_FLAGS}")

# ---------------------------------------------------------------------------------------------------
# The documentation against the build: every code block of README.md and docs/*.md runs (except those
# marked <!-- not run: REASON -->), docs/outputs.md names every key and column the command writes,
# docs/python.md gives the module's signatures, and the messages of dds/idl agree with their .msg files.
# (docs/scenario-keys.md is checked by ScenarioFile.TheKeyTablePageIsTheGeneratedOne.)
find_package(Python 3.9 COMPONENTS Interpreter)
if(Python_Interpreter_FOUND)
  add_test(NAME docs_msg_idl COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_msg_idl.py
                                     ${PROJECT_SOURCE_DIR}/dds)
endif()
if(TARGET formation_cli AND Python_Interpreter_FOUND)
  add_test(NAME docs_outputs
           COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_outputs_doc.py $<TARGET_FILE:formation_cli>
                   ${PROJECT_SOURCE_DIR}/docs/outputs.md ${CMAKE_CURRENT_BINARY_DIR}/docs-outputs)
  # The tracking laws' comparison (scripts/compare_laws.py) on 30 s of the default scenario, one seed, run
  # twice: the table is produced and all but its cost column is the same both times.
  add_test(NAME compare_laws_small
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/compare_laws.py
                   --formation $<TARGET_FILE:formation_cli> --scenarios ${CMAKE_CURRENT_SOURCE_DIR}/record/first_30s.yaml
                   --seeds 1 --work ${CMAKE_CURRENT_BINARY_DIR}/compare-laws --check-deterministic)
  set_tests_properties(compare_laws_small PROPERTIES PASS_REGULAR_EXPRESSION "\\| first_30s \\| regulated_pure_pursuit \\|")
endif()
if(TARGET formation_cli AND TARGET formation_dds AND TARGET formation_python AND Python_Interpreter_FOUND)
  file(GLOB FORMATION_DOC_PAGES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
  # FORMATION_PYTHON_TEST_ENV (python/CMakeLists.txt): the module's path and, under the sanitizers, their
  # runtimes preloaded into the uninstrumented interpreter.
  add_test(NAME docs_code_blocks
           COMMAND ${CMAKE_COMMAND} -E env ${FORMATION_PYTHON_TEST_ENV}
                   ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/run_doc_blocks.py
                   --formation $<TARGET_FILE:formation_cli> --source ${PROJECT_SOURCE_DIR}
                   --work ${CMAKE_CURRENT_BINARY_DIR}/doc-blocks --python ${Python_EXECUTABLE}
                   --python-path ${PROJECT_BINARY_DIR}/python ${PROJECT_SOURCE_DIR}/README.md ${FORMATION_DOC_PAGES})
  set_tests_properties(docs_code_blocks PROPERTIES TIMEOUT 1800)
  add_test(NAME docs_python_signatures
           COMMAND ${CMAKE_COMMAND} -E env ${FORMATION_PYTHON_TEST_ENV}
                   ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_python_signatures.py
                   ${PROJECT_SOURCE_DIR}/docs/python.md)
endif()
