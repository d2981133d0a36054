find_package(benchmark REQUIRED)
add_executable(bench_continuum bench_continuum.cpp)
target_link_libraries(bench_continuum PRIVATE granwave::core granwave::continuum benchmark::benchmark)
