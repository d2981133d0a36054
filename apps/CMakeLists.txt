add_executable(granwave granwave.cpp pipeline.cpp fit_json.cpp fitting.cpp study_results.cpp)
target_link_libraries(granwave PRIVATE granwave::core granwave::continuum granwave::fit granwave::dem granwave_warnings
  CLI11::CLI11 nlohmann_json::nlohmann_json MPI::MPI_CXX)
set_target_properties(granwave PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# The report script: the one installed beside the binary (found from its own path, so that a
# moved installation keeps finding its own), or the source tree's for the build tree's binary.
include(GNUInstallDirs)
file(RELATIVE_PATH report_from_bindir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/granwave/report.py)
target_compile_definitions(granwave PRIVATE
  GRANWAVE_REPORT_SCRIPT_FROM_BINDIR="${report_from_bindir}"
  GRANWAVE_BUILD_DIR="${CMAKE_BINARY_DIR}"
  GRANWAVE_SOURCE_REPORT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/report.py")

# cmake --install: the binary, the report script, the cases and examples (share/granwave),
# the docs (share/doc/granwave), the man page (made from the help text by help2man) and the
# bash completion (share/bash-completion/completions, where bash-completion looks).
install(TARGETS granwave RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/scripts/report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/granwave)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/cases ${PROJECT_SOURCE_DIR}/examples DESTINATION ${CMAKE_INSTALL_DATADIR}/granwave
  USE_SOURCE_PERMISSIONS)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/scripts/granwave-completion.bash
  DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME granwave)
find_program(HELP2MAN help2man)
if(HELP2MAN)
  add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/granwave.1
    COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/make-man.sh $<TARGET_FILE:granwave> ${CMAKE_BINARY_DIR}/granwave.1
    DEPENDS granwave ${PROJECT_SOURCE_DIR}/scripts/make-man.sh
    COMMENT "granwave.1 from the help text (help2man)")
  add_custom_target(granwave_man ALL DEPENDS ${CMAKE_BINARY_DIR}/granwave.1)
  install(FILES ${CMAKE_BINARY_DIR}/granwave.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
else()
  message(STATUS "granwave: no help2man: no man page (scripts/install-deps.sh installs it)")
endif()
