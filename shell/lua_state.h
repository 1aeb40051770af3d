// Creation of a fully populated Lua state and the protected-call helpers every command uses.
#pragma once

#include <lua.hpp>

#include <memory>
#include <string>

namespace tp::shell {

// Owns a lua_State; closing it runs every __gc/__close (so the store closes its runs).
struct LuaStateDeleter {
  void operator()(lua_State* L) const;
};
using LuaState = std::unique_ptr<lua_State, LuaStateDeleter>;

// A fresh state with the standard libraries and every module of the `taskphase` table.
LuaState new_lua_state();

// Message handler for lua_pcall: turns the error into "message\nstack traceback: ...".
int traceback_handler(lua_State* L);

// Calls the function below `nargs` arguments on the stack under traceback_handler, with Ctrl-C
// turned into a Lua error for the duration of the call. Returns the lua_pcall status; on error the
// message (with traceback) is left on the stack.
int protected_call(lua_State* L, int nargs, int nresults);

// True if the last protected_call ended because of Ctrl-C (cleared by each protected_call).
bool last_call_interrupted();

// Reports the error message at the top of the stack on stderr and pops it.
void report_error(lua_State* L);

}  // namespace tp::shell
