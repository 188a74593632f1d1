find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per test file; CTest sees every GoogleTest case on its own.
function(formation_add_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE formation GTest::gtest_main formation_warnings ${ARGN})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

formation_add_test(test_uwb)
formation_add_test(test_pose_ekf)
formation_add_test(test_motor)
formation_add_test(test_path)
formation_add_test(test_wheel_pid)
formation_add_test(test_arc_length)
formation_add_test(test_velocity_profile)
