# Writes the version source with the git revision of the tree being built (run at every build,
# so outputs name the revision that made them; configure_file leaves the file alone, and nothing
# recompiles, when the revision did not change).
execute_process(COMMAND git describe --always --dirty --abbrev=12
  WORKING_DIRECTORY ${SOURCE_DIR} OUTPUT_VARIABLE GRANWAVE_GIT_REVISION
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT GRANWAVE_GIT_REVISION)
  set(GRANWAVE_GIT_REVISION "unknown")
endif()
configure_file(${SOURCE_DIR}/core/src/version.cpp.in ${OUTPUT} @ONLY)
