add_library(granwave_core
  src/errors.cpp src/units.cpp src/case.cpp src/atomic_file.cpp src/profile.cpp
  src/fields.cpp src/mode_projection.cpp src/memory.cpp src/lock.cpp src/checksum.cpp src/resources.cpp src/study.cpp src/format.cpp ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_library(granwave::core ALIAS granwave_core)
add_dependencies(granwave_core granwave_version)
target_include_directories(granwave_core PUBLIC include)
target_link_libraries(granwave_core PRIVATE granwave_warnings tomlplusplus::tomlplusplus netCDF::netcdf ${CMAKE_DL_LIBS})
