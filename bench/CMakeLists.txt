find_package(benchmark REQUIRED)

function(formation_add_bench name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE formation benchmark::benchmark formation_warnings ${ARGN})
endfunction()

if(TARGET formation_io)
  formation_add_bench(bench_run formation_io)
  # The cost model of docs/design.md: ns per work unit of each stage the budget bounds.
  formation_add_bench(bench_cost_model formation_io)
endif()
formation_add_bench(bench_plan)
formation_add_bench(bench_proximity)
formation_add_bench(bench_laws)
formation_add_bench(bench_obstacles)
formation_add_bench(bench_route)
formation_add_bench(bench_safety)
formation_add_bench(bench_localize)
