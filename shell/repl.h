// The interactive Lua shell: line editing, history, completion, auto-printing, multi-line chunks.
#pragma once

#include <lua.hpp>

#include <string>
#include <vector>

namespace tp::shell {

// Runs the read-eval-print loop on `L` until end of input (Ctrl-D) or os.exit(). Closes the runs
// the session left open as finished. Returns the process exit status (0).
int run_repl(lua_State* L);

// Completions of `text` (e.g. "taskphase.st" or "db:ne") among globals, nested table fields,
// methods of userdata/table metatables and Lua keywords. Never runs Lua code.
std::vector<std::string> complete(lua_State* L, const std::string& text);

// Where history is kept: $TP_HISTORY if set, else ~/.taskphase_history ("" if no home).
std::string history_path();

}  // namespace tp::shell
