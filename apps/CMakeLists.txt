add_executable(granwave granwave.cpp)
target_link_libraries(granwave PRIVATE granwave::core granwave::continuum granwave::fit granwave::dem granwave_warnings
  CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(granwave PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
