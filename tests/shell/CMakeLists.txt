# Tests of the taskphase executable: scripts, errors, arguments, sql, progress, the REPL (through a
# pseudo-terminal), printing and completion.
tp_add_gtest(test_shell test_shell.cpp test_repl.cpp test_shell_units.cpp
             LIBS tp_shell util LABELS fast)
target_compile_definitions(test_shell PRIVATE TP_TASKPHASE_BIN="$<TARGET_FILE:taskphase>")
add_dependencies(test_shell taskphase)

# `cmake --install` into a temporary prefix, scripts run by name from there (a few seconds).
add_test(NAME shell.install COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_install.sh
                                    $<TARGET_FILE:taskphase> ${CMAKE_BINARY_DIR})
set_tests_properties(shell.install PROPERTIES LABELS fast TIMEOUT 300 FAIL_REGULAR_EXPRESSION "FAIL:")
