// Openers of the Lua modules that make up the `taskphase` table; lua_state.cpp calls each one.
#pragma once

#include <lua.hpp>

#include <string>

namespace tp::shell {

// To add a module: implement `void open_<name>_module(lua_State*)` in shell/lua_<name>.cpp (it
// installs its functions under the `taskphase` table, see tp::lua::push_taskphase_table), declare
// it here, add the file to shell/CMakeLists.txt and one line to the list in shell/lua_state.cpp.
void open_store_module(lua_State* L);     // taskphase.store (shell/lua_store.cpp)
void open_progress_module(lua_State* L);  // taskphase.progress (shell/lua_progress.cpp)
void open_env_module(lua_State* L);       // taskphase.make/evaluate/array (shell/lua_env.cpp)
void open_learners_module(lua_State* L);  // taskphase.ppo/load, agents (shell/lua_learners.cpp)
void open_airl_module(lua_State* L);      // taskphase.airl/load_airl (shell/lua_airl.cpp)
// taskphase.ddpg/td3/her/load_off_policy (shell/lua_off_policy.cpp)
void open_off_policy_module(lua_State* L);
void open_mpi_module(lua_State* L);  // taskphase.mpi: rank, size, world (shell/lua_mpi.cpp)
void open_bench_module(lua_State* L);  // taskphase.bench: stepping, blas (shell/lua_bench.cpp)

// After a script error on one rank of an MPI job of more than one process: ends every rank
// (MPI_Abort with `code`), since the others would wait for this one forever. Returns at once in
// a single process.
void abort_other_ranks(int code);

// Called by the shell when a Lua state ends, so runs opened by its script are closed with the
// right status: "finished" after a clean end, "failed" (with `error`) after an error,
// "interrupted" after Ctrl-C. Implemented by the store module.
enum class StateEnd { clean, failed, interrupted };
void close_open_runs(lua_State* L, StateEnd how, const std::string& error);

}  // namespace tp::shell
