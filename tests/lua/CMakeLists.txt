# Lua-level tests: scripts run by the real `taskphase` binary, each printing "N passed, M failed".
foreach(script test_schedules)
  add_test(NAME lua.${script}
           COMMAND taskphase run ${CMAKE_CURRENT_SOURCE_DIR}/${script}.lua
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(lua.${script} PROPERTIES LABELS fast TIMEOUT 120)
endforeach()
