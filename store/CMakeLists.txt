# store/: the SQLite results store (runs, phases, metrics, episodes, checkpoints). Used only by shell/.

# The schema is compiled into the binary so `taskphase` works from any directory.
set(TP_SCHEMA_FILE ${CMAKE_SOURCE_DIR}/data/sql/schema.sql)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TP_SCHEMA_FILE})
file(READ ${TP_SCHEMA_FILE} TP_SCHEMA_SQL)
configure_file(schema_sql.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/store/schema_sql.h @ONLY)

add_library(tp_store STATIC sqlite.cpp results_store.cpp)
target_include_directories(tp_store PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(tp_store PRIVATE TP_GIT_VERSION="${TP_GIT_VERSION}")
target_link_libraries(tp_store PUBLIC SQLite::SQLite3 tp_core)
