// Runs a Lua chunk on a real state and returns its string result: the tests' window into bindings.
#pragma once

#include <string>

#include "shell/lua_state.h"

namespace tp::shell {

// Runs `code` (which must end in `return <string>`) and returns that string, or "error: ..." with
// the message and traceback. Leaves the stack empty.
inline std::string run_lua_chunk(lua_State* L, const std::string& code) {
  if (luaL_loadstring(L, code.c_str()) != LUA_OK) return lua_tostring(L, -1);
  if (protected_call(L, 0, 1) != LUA_OK) {
    std::string e = lua_tostring(L, -1);
    lua_settop(L, 0);
    return "error: " + e;
  }
  std::string out = lua_isstring(L, -1) ? lua_tostring(L, -1) : "(not a string)";
  lua_settop(L, 0);
  return out;
}

}  // namespace tp::shell
