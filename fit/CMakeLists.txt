add_library(granwave_fit src/profile_fit.cpp src/analyse.cpp src/derived.cpp src/ensemble.cpp
  src/dispersion_map.cpp)
add_library(granwave::fit ALIAS granwave_fit)
target_include_directories(granwave_fit PUBLIC include PRIVATE src)
target_link_libraries(granwave_fit
  PUBLIC granwave::core Eigen3::Eigen
  PRIVATE granwave_warnings granwave::continuum PkgConfig::FFTW3 netCDF::netcdf nlohmann_json::nlohmann_json)
