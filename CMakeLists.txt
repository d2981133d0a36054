# granwave: signal propagation through dense granular systems (DEM + damped wave equation).
cmake_minimum_required(VERSION 3.25)
# C is enabled because SUNDIALS' CMake config refers to MPI::MPI_C.
project(granwave VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GRANWAVE_WERROR "Treat warnings as errors" OFF)
option(GRANWAVE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(GRANWAVE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

add_library(granwave_warnings INTERFACE)
target_compile_options(granwave_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${GRANWAVE_WERROR}>:-Werror>)

# --- dependencies: Debian 12 packages only (scripts/install-deps.sh) ---
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
find_package(netCDF REQUIRED)
find_package(ZLIB REQUIRED)  # gzip dumps (granwave coarse-grain)
find_package(LAMMPS QUIET)   # optional: the LAMMPS engine (dem.engine = "lammps")

# --- version: release number plus the git revision of the tree at build time ---
set(GRANWAVE_VERSION_CPP ${CMAKE_BINARY_DIR}/generated/version.cpp)
execute_process(COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${GRANWAVE_VERSION_CPP}
  -DPROJECT_VERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake)
add_custom_target(granwave_version ALL
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${GRANWAVE_VERSION_CPP}
    -DPROJECT_VERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${GRANWAVE_VERSION_CPP}
  COMMENT "git revision -> version.cpp")

add_subdirectory(core)
add_subdirectory(continuum)
add_subdirectory(fit)
add_subdirectory(dem)
add_subdirectory(apps)

if(GRANWAVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GRANWAVE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
