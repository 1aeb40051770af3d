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
# The CleanRL-style torch example runs two updates on the pendulum and on the tank (python3-torch).
if(TARGET tp_python_core)
  add_test(NAME python.cleanrl_example
           COMMAND sh -c "set -e; for d in 'pendulum --total-timesteps 8192 --eval-episodes 5' 'tank --num-envs 4 --num-steps 64 --total-timesteps 512 --eval-episodes 1'; do ${TP_PYTHON_EXECUTABLE} ${CMAKE_SOURCE_DIR}/examples/cleanrl_ppo.py --domain $d > out.json; grep -q '\"updates\": 2' out.json; grep -q 'eval_return' out.json; done; echo '2 passed, 0 failed'"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.cleanrl_example PROPERTIES LABELS "python;fast" TIMEOUT 300
                       ENVIRONMENT PYTHONPATH=${CMAKE_BINARY_DIR}/python)
endif()
if(TARGET tp_python_core)
  add_test(NAME python.demos
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
                   ${TP_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_demos.py
                   $<TARGET_FILE:taskphase> ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.demos PROPERTIES LABELS "python;fast" TIMEOUT 300)
endif()
