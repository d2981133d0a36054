find_package(benchmark REQUIRED)
add_executable(bench_continuum bench_continuum.cpp)
target_link_libraries(bench_continuum PRIVATE granwave::core granwave::continuum benchmark::benchmark)
add_executable(bench_fit bench_fit.cpp)
target_link_libraries(bench_fit PRIVATE granwave::core granwave::continuum granwave::fit benchmark::benchmark)
add_executable(bench_dem bench_dem.cpp)
target_link_libraries(bench_dem PRIVATE granwave::dem benchmark::benchmark)
target_compile_definitions(bench_dem PRIVATE GRANWAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Whole runs of granwave and LAMMPS side by side (each a process; bench/dem_vs_lammps.sh runs it).
add_executable(bench_vs_lammps bench_vs_lammps.cpp)
target_link_libraries(bench_vs_lammps PRIVATE benchmark::benchmark)
target_compile_definitions(bench_vs_lammps PRIVATE GRANWAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                   GRANWAVE_BINARY="$<TARGET_FILE:granwave>")
add_dependencies(bench_vs_lammps granwave)
# Each CPU's arithmetic, cache and memory rates alone and with the others busy (the machine's
# state beside a side-by-side run; bench/dem_vs_lammps.sh runs it).
find_package(Threads REQUIRED)
add_executable(vcpu_probe vcpu_probe.cpp)
target_link_libraries(vcpu_probe PRIVATE Threads::Threads)
