// Human-readable rendering of Lua values for the REPL: tables pretty-printed, long ones truncated.
#pragma once

#include <lua.hpp>

#include <string>

namespace tp::shell {

struct PrettyOptions {
  int max_depth = 3;   // nested tables deeper than this print as {...}
  int max_items = 20;  // entries shown per table before "... (N more)"
  int width = 100;     // a table that fits in this many columns stays on one line
};

// Renders the value at `idx` without calling any Lua code except __tostring and __name.
std::string pretty(lua_State* L, int idx, const PrettyOptions& options = {});

}  // namespace tp::shell
