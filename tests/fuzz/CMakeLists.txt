# tests/fuzz/: one harness per parser of outside input. With TP_FUZZ=ON (clang) each is a libFuzzer
# executable, and ctest -L fuzz runs each for a bounded time from its seed corpus; otherwise each
# is built with replay_main.cpp and ctest replays its corpus once (label fast), so every build
# checks the corpus, the crash inputs found so far included, under its own sanitizers.
set(TP_FUZZ_SECONDS 15 CACHE STRING "Seconds each harness fuzzes in ctest -L fuzz")

set(tp_fuzz_harnesses
    map:tp_tank
    arm_model:tp_arm
    cmdline:tp_shell
    env_state:tp_shell
    agent_checkpoint:tp_shell
    airl_checkpoint:tp_shell
    run_checkpoint:tp_shell
    demonstrations:tp_learners
    config_lua:tp_shell)

foreach(pair ${tp_fuzz_harnesses})
  string(REPLACE ":" ";" parts ${pair})
  list(GET parts 0 name)
  list(GET parts 1 lib)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(TP_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${name} fuzz_${name}.cpp replay_main.cpp)
  endif()
  target_link_libraries(fuzz_${name} PRIVATE ${lib})
  target_compile_definitions(fuzz_${name} PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  if(TP_FUZZ)
    # New inputs go to a scratch directory in the build tree; the checked-in corpus is read only.
    set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${name})
    file(MAKE_DIRECTORY ${work})
    add_test(NAME fuzz.${name}
             COMMAND fuzz_${name} -max_total_time=${TP_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
                     -print_final_stats=1 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/${name}-
                     ${work} ${corpus})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  else()
    add_test(NAME fuzz_replay.${name} COMMAND fuzz_${name} ${corpus})
    set_tests_properties(fuzz_replay.${name} PROPERTIES LABELS fast TIMEOUT 120)
  endif()
endforeach()
