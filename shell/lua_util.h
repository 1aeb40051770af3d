// Small helpers every Lua binding uses: exception-safe entry points, config tables, userdata
// checks.
#pragma once

#include <lua.hpp>

#include <stdexcept>
#include <string>

#include "core/config.h"

namespace tp::lua {

// Wraps a binding so that a C++ exception becomes a Lua error carrying its message (never an
// abort). Lua's own errors (luaL_error, which throws in the C++ build of Lua) pass through.
// Usage: lua_pushcfunction(L, (tp::lua::guard<my_binding>));
template <int (*F)(lua_State*)>
int guard(lua_State* L) {
  std::string message;
  try {
    return F(L);
  } catch (const std::exception& e) {
    message = e.what();
  }
  // Raised outside the catch block so the C++ exception object is already destroyed. Prefixed
  // with the calling script's "file:line:" like luaL_error's messages.
  luaL_where(L, 1);
  lua_pushstring(L, message.c_str());
  lua_concat(L, 2);
  return lua_error(L);
}

// Converts the Lua table at `idx` into a Config. Accepted values: numbers, booleans, strings and
// arrays of numbers; nested tables with string keys are flattened with dots ("opt.key").
// Any other value type raises a Lua error naming the key.
Config config_from_table(lua_State* L, int idx);

// Pushes a Config as a Lua table (inverse of config_from_table for flat keys).
void push_config(lua_State* L, const Config& config);

// Reads field `key` of the table at `idx` as a Config value if present (for option tables that
// mix plain options with objects such as a policy): returns false when absent.
bool has_field(lua_State* L, int idx, const char* key);

// Registers `fn` under name `name` in the table at the top of the stack, wrapped by guard<>.
#define TP_LUA_FIELD(L, name, fn) \
  (lua_pushcfunction((L), (::tp::lua::guard<fn>)), lua_setfield((L), -2, (name)))

// Returns the `taskphase` global table, creating it if needed (pushed on the stack).
void push_taskphase_table(lua_State* L);

}  // namespace tp::lua
