# Benchmark programs (not tests): they print figures. bench/run_bus_bench.sh runs them all.
add_executable(bus_bench bus_bench.cpp)
target_link_libraries(bus_bench PRIVATE sm_core sm_test_support)
add_dependencies(bus_bench sm-bus-echo)
add_executable(bus_bench_cyclone bus_bench_cyclone.cpp)
target_link_libraries(bus_bench_cyclone PRIVATE sm_types_cyclone sm_test_support)
set_target_properties(bus_bench bus_bench_cyclone PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
