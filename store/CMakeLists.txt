# store/: the SQLite results store (runs, phases, metrics, episodes, checkpoints) and merging of
# stores. Used only by shell/.

# The schema is compiled into the binary so `taskphase` works from any directory.
set(TP_SCHEMA_FILE ${CMAKE_SOURCE_DIR}/data/sql/schema.sql)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TP_SCHEMA_FILE})
file(READ ${TP_SCHEMA_FILE} TP_SCHEMA_SQL)
configure_file(schema_sql.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/store/schema_sql.h @ONLY)

# The code version stored with every run, refreshed on every build.
set(TP_VERSION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/store/code_version.h)
add_custom_target(tp_code_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${TP_VERSION_HEADER}
          -DFALLBACK=${TP_GIT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/code_version.cmake
  BYPRODUCTS ${TP_VERSION_HEADER}
  COMMENT "Checking the code version")

add_library(tp_store STATIC sqlite.cpp results_store.cpp merge.cpp run_checkpoint.cpp code_version.cpp)
add_dependencies(tp_store tp_code_version)
target_include_directories(tp_store PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(tp_store PUBLIC SQLite::SQLite3 tp_core)
