find_package(benchmark REQUIRED)

function(formation_add_bench name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE formation benchmark::benchmark formation_warnings ${ARGN})
endfunction()

if(TARGET formation_io)
  formation_add_bench(bench_run formation_io)
endif()
formation_add_bench(bench_plan)
formation_add_bench(bench_proximity)
