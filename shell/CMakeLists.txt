# shell/: the `taskphase` executable — Lua bindings of every layer, the REPL and the subcommands.

# tp_shell holds every binding and subcommand; the executable is only main.cpp.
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
  cmd_repl.cpp
  cmd_sql.cpp
)

# ============================================================================================
# OTHER AREAS: add your binding or subcommand file here, one line each, e.g.
#   target_sources(tp_shell PRIVATE lua_env.cpp)
# then register it: a Lua module in lua_modules.h + lua_state.cpp (open_modules), a subcommand in
# the X-list of commands.cpp.
# ============================================================================================
target_sources(tp_shell PRIVATE lua_array.cpp lua_env.cpp cmd_bench_env.cpp)  # batched core
target_sources(tp_shell PRIVATE cmd_plot.cpp)  # learning curves
target_sources(tp_shell PRIVATE lua_learners.cpp cmd_bench_ppo.cpp)  # PPO, BC, bench ppo
target_sources(tp_shell PRIVATE cmd_render.cpp trained_policy.cpp)  # pictures of one episode
target_sources(tp_shell PRIVATE lua_airl.cpp)  # AIRL for reward phasing

target_link_libraries(tp_shell PUBLIC tp_store tp_engine tp_core PkgConfig::LUA PkgConfig::LIBEDIT)
# batch/ and learners/ are built by their own folders; link them once they define their targets.
foreach(lib tp_batch tp_learners)
  if(TARGET ${lib})
    target_link_libraries(tp_shell PUBLIC ${lib})
  endif()
endforeach()

add_executable(taskphase main.cpp)
target_link_libraries(taskphase PRIVATE tp_shell)
