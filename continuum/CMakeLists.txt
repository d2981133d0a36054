add_library(granwave_continuum
  src/dispersion.cpp src/exact.cpp src/common.cpp src/time_domain.cpp src/frequency_domain.cpp
  src/run_case.cpp)
add_library(granwave::continuum ALIAS granwave_continuum)
target_include_directories(granwave_continuum PUBLIC include PRIVATE src)
target_link_libraries(granwave_continuum
  PUBLIC granwave::core
  PRIVATE granwave_warnings PkgConfig::PETSC MPI::MPI_C MPI::MPI_CXX
          SUNDIALS::arkode SUNDIALS::nvecpetsc nlohmann_json::nlohmann_json)
