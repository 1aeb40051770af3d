# The Python package against the engine and the Lua path (numpy only, a few seconds).
if(TARGET tp_python_core)
  add_test(NAME python.vec_env
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
                   ${TP_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_vec_env.py
                   $<TARGET_FILE:taskphase>)
  set_tests_properties(python.vec_env PROPERTIES LABELS "python;fast" TIMEOUT 300)
endif()
if(TARGET tp_python_core)
  add_test(NAME python.adapters
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
                   ${TP_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_adapters.py
                   $<TARGET_FILE:taskphase> ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.adapters PROPERTIES LABELS "python;fast" TIMEOUT 300)
endif()
if(TARGET tp_python_core)
  add_test(NAME python.export
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
                   ${TP_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_export.py
                   $<TARGET_FILE:taskphase> ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.export PROPERTIES LABELS "python;fast" TIMEOUT 300)
endif()
