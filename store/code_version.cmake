# Writes the code version header at build time (not only at configure time), so every run records
# the commit it was built from. Rewrites the file only when the version changed.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${SRC}
                OUTPUT_VARIABLE version OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE rc ERROR_QUIET)
if(NOT rc EQUAL 0 OR NOT version)
  set(version "${FALLBACK}")
endif()
set(text "// Generated at build time by store/code_version.cmake.\n#pragma once\n#define TP_CODE_VERSION \"${version}\"\n")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
endif()
if(NOT "${old}" STREQUAL "${text}")
  file(WRITE ${OUT} "${text}")
endif()
