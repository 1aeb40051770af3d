# Lua-level tests: scripts run by the real `taskphase` binary, each printing "N passed, M failed".
# test_phasing_run trains for real (about 25 s in Release), so it is `slow`: the sanitizer pass
# skips it.
foreach(pair test_schedules:fast test_presets:fast test_phasing_run:slow test_learning_health:slow test_bench_train:slow
             test_thread_determinism:slow)
  string(REPLACE ":" ";" parts ${pair})
  list(GET parts 0 script)
  list(GET parts 1 label)
  add_test(NAME lua.${script}
           COMMAND taskphase run ${CMAKE_CURRENT_SOURCE_DIR}/${script}.lua
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(lua.${script} PROPERTIES LABELS ${label} TIMEOUT 300)
endforeach()

# SIGKILL mid-run, then resume: a process-level test, so a shell script drives the binary.
add_test(NAME lua.resume_after_kill
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_resume_after_kill.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.resume_after_kill PROPERTIES LABELS slow TIMEOUT 300)

# scripts/evaluate.lua on a short run's checkpoint (a few seconds).
add_test(NAME lua.evaluate_script
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_evaluate_script.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.evaluate_script PROPERTIES LABELS slow TIMEOUT 300)

# init=PATH:RUN starts a new run from another run's network (a fine-tune; a few seconds).
add_test(NAME lua.init_from
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_init_from.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.init_from PROPERTIES LABELS slow TIMEOUT 300)

# resume=ID alone continues a run with its own arguments; conflicting ones are refused by name
# and change nothing; budget= extends a finished run as if given at the start (a few seconds).
add_test(NAME lua.resume_args
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_resume_args.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.resume_args PROPERTIES LABELS slow TIMEOUT 300)

# The main job of README's first command, on a small budget: exit status, its message and the run
# it leaves in the database. The script's exit status decides (no PASS_REGULAR_EXPRESSION, which
# would make ctest ignore it).
add_test(NAME lua.quickstart
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_quickstart.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.quickstart PROPERTIES LABELS slow TIMEOUT 300)

# SIGKILL at random moments (5 kills on the tank, 4 on pick-and-place), resumed each time, against
# an uninterrupted run of the same seed (docs/testing.md). About 25 s and 30 s.
add_test(NAME lua.kill_at_random_tank
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_kill_at_random.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR} temporal.lua 5 3 domain=tank preset=quick env.episode_steps=2048 budget=40960 n=4
                 steps=2048 eval_every=3 eval_episodes=2 checkpoint_every=3 threads=2)
add_test(NAME lua.kill_at_random_pickplace
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_kill_at_random.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR} reward.lua 4 3 domain=pickplace preset=quick budget=20000
                 eval_every=3 eval_episodes=2 checkpoint_every=3 threads=2)
set_tests_properties(lua.kill_at_random_tank lua.kill_at_random_pickplace PROPERTIES LABELS slow
                     TIMEOUT 300)

# scripts/rnd.lua: a short RND run's rows in the store, and its resume against an uninterrupted
# run (three short runs, a few seconds in Release).
add_test(NAME lua.rnd_script
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_rnd_script.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.rnd_script PROPERTIES LABELS slow TIMEOUT 300)

# A full disk (a 1 MB tmpfs the test mounts) during a run, the resume once there is room, and a
# database on a read-only file system (docs/testing.md). Needs root for mount; skipped without.
add_test(NAME lua.disk_full
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_disk_full.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.disk_full PROPERTIES LABELS slow TIMEOUT 300 SKIP_RETURN_CODE 77)

# scripts/her.lua: a short HER-with-demonstrations run's rows, its resume against an uninterrupted
# run, and its bad options (a few seconds in Release).
add_test(NAME lua.her_script
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_her_script.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.her_script PROPERTIES LABELS slow TIMEOUT 300)

# Reference checks against rl-baselines3-zoo's table (docs/results.md, "Reference checks"): TD3
# and PPO on the pendulum at the zoo's settings and budgets, seed 1, above a bound below what 3
# seeds measured (TD3 -157.9 +- 1.7, PPO -190.8 +- 13.9). TD3 takes about 2.5 min in Release.
add_test(NAME lua.reference_td3
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_reference_pendulum.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR} td3 -200)
add_test(NAME lua.reference_ppo
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_reference_pendulum.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR} ppo -250)
set_tests_properties(lua.reference_td3 lua.reference_ppo PROPERTIES LABELS slow TIMEOUT 600)
# HER without demonstrations on the arm's reach task, seed 1, 6,000 steps (about 1.5 min).
add_test(NAME lua.reference_her_reach
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_reference_reach.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.reference_her_reach PROPERTIES LABELS slow TIMEOUT 600)

# scripts/sail.lua: a short SAIL run's rows (TD3, discriminator, teacher buffer), its resume
# against an uninterrupted run, the binding (clip, info, load) and its bad options (about 12 s of
# CPU in Release; over 2 min of wall time at nice 10 on a loaded machine).
add_test(NAME lua.sail_script
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_sail_script.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.sail_script PROPERTIES LABELS slow TIMEOUT 300)

# `mpirun -np K taskphase run`: one data-parallel run over K processes (docs/scaling.md). Only
# with MPI built; label mpi like tests/parallel's parallel_mpi. About 15-40 s each.
if(TP_MPI)
  foreach(mode np1 np2 reward kill)
    add_test(NAME lua.mpirun_${mode}
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_mpirun.sh ${mode} $<TARGET_FILE:taskphase>
                     ${CMAKE_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
    set_tests_properties(lua.mpirun_${mode} PROPERTIES LABELS mpi TIMEOUT 300)
  endforeach()
endif()

# scripts/effect.lua against hand-computed means, standard errors and Welch intervals (a second).
add_test(NAME lua.effect_script
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_effect_script.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.effect_script PROPERTIES LABELS fast TIMEOUT 120)

# config=show against the stored config of the same arguments run for real, its refusals of bad
# arguments and config=help's list (two tiny runs, a few seconds).
add_test(NAME lua.config_show
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_config_show.sh $<TARGET_FILE:taskphase>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(lua.config_show PROPERTIES LABELS fast TIMEOUT 120)
