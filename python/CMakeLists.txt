# python/: the `taskphase` Python package (taskphase._core, a pybind11 translation of VecEnv,
# and taskphase/__init__.py around it). Built when pybind11 and the Python headers are found;
# tools/install-deps.sh installs them. The package lands in build/python (PYTHONPATH=build/python).
set(TP_PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
if(EXISTS ${TP_PYTHON_EXECUTABLE})
  set(PYTHON_EXECUTABLE ${TP_PYTHON_EXECUTABLE})
  set(Python_EXECUTABLE ${TP_PYTHON_EXECUTABLE})
endif()
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "Python module: not built (pybind11-dev not found; tools/install-deps.sh installs it)")
  return()
endif()
message(STATUS "Python module: built for ${PYTHON_EXECUTABLE}")
# The static layers the module links go into a shared object: position-independent code (the
# same arithmetic, so the results stay those of the executable).
# -fno-semantic-interposition keeps GCC inlining within a file as it does without -fPIC.
foreach(t tp_core tp_tank tp_arm tp_pendulum tp_engine tp_batch)
  set_target_properties(${t} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${t} PRIVATE -fno-semantic-interposition)
endforeach()
pybind11_add_module(tp_python_core vec_env_module.cpp)
set_target_properties(tp_python_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/taskphase)
target_link_libraries(tp_python_core PRIVATE tp_batch tp_engine tp_core)
# The pure-Python part beside the compiled one, so build/python is an importable package.
set(TP_PYTHON_SOURCES __init__.py sb3.py results.py policy.py demos.py)
set(tp_python_copies)
foreach(f ${TP_PYTHON_SOURCES})
  set(out ${CMAKE_BINARY_DIR}/python/taskphase/${f})
  add_custom_command(OUTPUT ${out}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/taskphase/${f} ${out}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/taskphase/${f})
  list(APPEND tp_python_copies ${out})
endforeach()
add_custom_target(tp_python_package ALL DEPENDS ${tp_python_copies})
add_dependencies(tp_python_core tp_python_package)


# cmake --install: the package under PREFIX/lib/python3.X/dist-packages (on Debian's sys.path
# for the prefix /usr/local; elsewhere PYTHONPATH=PREFIX/lib/python3.X/dist-packages).
execute_process(COMMAND ${PYTHON_EXECUTABLE} -c "import sys; print(f'{sys.version_info[0]}.{sys.version_info[1]}')"
                OUTPUT_VARIABLE TP_PYTHON_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE)
install(TARGETS tp_python_core LIBRARY DESTINATION lib/python${TP_PYTHON_VERSION}/dist-packages/taskphase)
list(TRANSFORM TP_PYTHON_SOURCES PREPEND taskphase/)
install(FILES ${TP_PYTHON_SOURCES} DESTINATION lib/python${TP_PYTHON_VERSION}/dist-packages/taskphase)
