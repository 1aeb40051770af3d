// `taskphase repl`: the interactive shell (also what `taskphase` alone starts).
#include <cstdio>

#include "shell/commands.h"
#include "shell/lua_state.h"
#include "shell/repl.h"

namespace tp::shell {
namespace {

int repl_main(int argc, char** argv) {
  if (argc > 1) {
    std::fprintf(stderr,
                 "taskphase repl: unexpected argument '%s' (to run a script first, use "
                 "taskphase -i FILE.lua)\n",
                 argv[1]);
    return 2;
  }
  LuaState state = new_lua_state();
  return run_repl(state.get());
}

}  // namespace

extern const Command command_repl{
    "repl", "", "interactive Lua shell with the taskphase table",
    "Reads Lua statements or expressions line by line and runs them in one Lua state.\n\n"
    "  - results of expressions are printed (tables pretty-printed, nested or long ones\n"
    "    truncated: 3 levels, 20 entries per table)\n"
    "  - an unfinished chunk (e.g. the first line of a for loop) continues on the next line\n"
    "    with the prompt '>>'\n"
    "  - TAB completes globals, keywords, nested fields (taskphase.st<TAB>) and methods\n"
    "    (db:ne<TAB>)\n"
    "  - history is kept in ~/.taskphase_history (or the file named by $TP_HISTORY)\n"
    "  - Ctrl-C interrupts the running command and returns to the prompt; at the prompt it\n"
    "    discards the line; Ctrl-D at an empty prompt exits\n"
    "  - errors print a traceback and the session continues\n\n"
    "`taskphase -i FILE.lua [key=value ...]` runs a script first and keeps its globals.\n"
    "When input is not a terminal, lines are read plainly without editing or a banner.\n",
    repl_main};

}  // namespace tp::shell
