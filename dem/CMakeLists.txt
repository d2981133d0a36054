find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(granwave_dem src/contact.cpp src/packing.cpp src/engine.cpp src/neighbours.cpp src/pair_kernel.cpp src/contact_events.cpp src/sums.cpp src/integrate.cpp src/balance.cpp src/team.cpp src/packing_io.cpp src/measure.cpp src/dump.cpp src/lammps_run.cpp src/prepare.cpp src/run.cpp src/checkpoint.cpp)
add_library(granwave::dem ALIAS granwave_dem)
target_include_directories(granwave_dem PUBLIC include PRIVATE src)
target_link_libraries(granwave_dem PUBLIC granwave::core OpenMP::OpenMP_CXX PRIVATE granwave_warnings nlohmann_json::nlohmann_json ZLIB::ZLIB)
# g++ vectorises the pair loop only if the square root sets no errno and floating-point
# operations may be assumed not to trap (otherwise the selects stay branches and if-conversion
# gives up: "tree could trap"). Neither changes a result.
# -ffp-contract=off: g++ fused multiply-adds differently in a vectorised loop body and its
# scalar remainder, so a pair's contact-event test could differ with the thread split (which
# moves pairs between the two); without contraction both round alike (docs/dem.md).
# -funroll-loops: a few per cent faster, the same bits.
target_compile_options(granwave_dem PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off -funroll-loops)
# LAMMPS through its library (dem.engine = "lammps"), where the build found liblammps-dev.
if(LAMMPS_FOUND)
  target_compile_definitions(granwave_dem PRIVATE GRANWAVE_HAVE_LAMMPS)
  target_link_libraries(granwave_dem PRIVATE LAMMPS::lammps MPI::MPI_CXX)
  message(STATUS "granwave: the LAMMPS engine (liblammps ${LAMMPS_VERSION})")
else()
  message(STATUS "granwave: no liblammps-dev: dem.engine = \"lammps\" is refused (install it and rebuild)")
endif()
