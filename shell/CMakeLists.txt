# shell/: the `taskphase` executable — Lua bindings of every layer, the REPL and the subcommands.

# tp_shell holds every binding and subcommand; the executable is only main.cpp. A new binding or
# subcommand adds its file here and registers itself: a Lua module in lua_modules.h + lua_state.cpp
# (open_modules), a subcommand in the X-list of commands.cpp.
add_library(tp_shell STATIC
  lua_util.cpp
  lua_state.cpp
  lua_store.cpp
  lua_progress.cpp
  progress.cpp
  pretty_print.cpp
  repl.cpp
  commands.cpp
  cmd_run.cpp
  run_args.cpp
  script_path.cpp    # `taskphase run NAME`: installed and source-tree scripts
  cmd_repl.cpp
  cmd_sql.cpp
  cmd_merge.cpp      # results databases into one
  cmd_sweep.cpp      # grids of runs, locally or as a Slurm job array (sweep/)
  lua_array.cpp      # batched core
  lua_env.cpp
  cmd_bench_env.cpp
  cmd_plot.cpp       # learning curves
  cmd_export.cpp     # a PPO agent as numpy arrays
  cmd_demos.cpp      # the demonstrator's episodes as numpy arrays
  lua_learners.cpp   # PPO, BC, bench ppo
  lua_iteration.cpp  # agent:iterate's table, both agent kinds
  cmd_bench_ppo.cpp
  cmd_bench_off_policy.cpp
  cmd_render.cpp     # pictures of one episode
  trained_policy.cpp
  lua_airl.cpp       # AIRL for reward phasing
  lua_off_policy.cpp # DDPG, TD3 and HER (off-policy agents)
  lua_mpi.cpp        # taskphase.mpi: the ranks of a data-parallel run
  lua_bench.cpp      # taskphase.bench: the limits bench_train measures against
)
# The shell is the one layer that names domains: it builds them with the engine's registry and
# hands them to batch/ and learners/.
target_link_libraries(tp_shell PUBLIC tp_learners tp_bench_timing tp_batch tp_engine tp_store tp_sweep tp_core PkgConfig::LUA
                      PkgConfig::LIBEDIT PkgConfig::CAIRO PkgConfig::FONTCONFIG)

target_compile_definitions(tp_shell PRIVATE TP_PROJECT_VERSION="${PROJECT_VERSION}"
                                           TP_SOURCE_SCRIPTS="${CMAKE_SOURCE_DIR}/scripts")

add_executable(taskphase main.cpp)
target_link_libraries(taskphase PRIVATE tp_shell)
