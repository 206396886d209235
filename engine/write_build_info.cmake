# Writes OUTPUT from TEMPLATE with the source tree's `git describe --always --dirty`: run at
# configure time and again at every build (engine/CMakeLists.txt), so that a binary built from
# an edited tree says -dirty and one built after a commit names that commit, with no reconfigure.
# configure_file leaves an unchanged OUTPUT as it is, so only a changed hash recompiles it.
execute_process(COMMAND git describe --always --dirty --abbrev=12
  WORKING_DIRECTORY ${SOURCE_DIR} OUTPUT_VARIABLE DILATANCY_GIT_HASH
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT DILATANCY_GIT_HASH)
  set(DILATANCY_GIT_HASH "unknown")
endif()
configure_file(${TEMPLATE} ${OUTPUT} @ONLY)
