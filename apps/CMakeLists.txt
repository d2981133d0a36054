add_executable(granwave granwave.cpp pipeline.cpp fit_json.cpp fitting.cpp study_results.cpp)
target_link_libraries(granwave PRIVATE granwave::core granwave::continuum granwave::fit granwave::dem granwave_warnings
  CLI11::CLI11 nlohmann_json::nlohmann_json MPI::MPI_CXX)
set_target_properties(granwave PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# The report script: the installed copy first, then the source tree's.
include(GNUInstallDirs)
target_compile_definitions(granwave PRIVATE
  GRANWAVE_INSTALLED_REPORT_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/granwave/report.py"
  GRANWAVE_SOURCE_REPORT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/report.py")
install(TARGETS granwave RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/scripts/report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/granwave)
