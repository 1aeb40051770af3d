# The Python package against the engine, the shell and the Lua path (numpy, pandas, torch; a few
# seconds each). Each test script gets the taskphase binary and its own scratch directory.
if(TARGET tp_python_core)
  function(tp_python_test name script)
    add_test(NAME python.${name}
             COMMAND ${TP_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${script} $<TARGET_FILE:taskphase>
                     ${ARGN}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(python.${name} PROPERTIES LABELS "python;fast" TIMEOUT 300
                         ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}")
  endfunction()
  tp_python_test(vec_env test_vec_env.py)
  tp_python_test(adapters test_adapters.py ${CMAKE_CURRENT_BINARY_DIR})
  tp_python_test(export test_export.py ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
  tp_python_test(demos test_demos.py ${CMAKE_CURRENT_BINARY_DIR})
  tp_python_test(demos_into_learners test_demos_into_learners.py ${CMAKE_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/demos_into_learners)
  # The CleanRL-style torch example runs two updates on the pendulum and on the tank.
  add_test(NAME python.cleanrl_example
           COMMAND sh -c "set -e; for d in 'pendulum --total-timesteps 8192 --eval-episodes 5' 'tank --num-envs 4 --num-steps 64 --total-timesteps 512 --eval-episodes 1'; do ${TP_PYTHON_EXECUTABLE} ${CMAKE_SOURCE_DIR}/examples/cleanrl_ppo.py --domain $d > out.json; grep -q '\"updates\": 2' out.json; grep -q 'eval_return' out.json; done; echo '2 passed, 0 failed'"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.cleanrl_example PROPERTIES LABELS "python;fast" TIMEOUT 300
                       ENVIRONMENT PYTHONPATH=${CMAKE_BINARY_DIR}/python)
endif()
