// `taskphase run FILE.lua [key=value ...]`: runs a script with its arguments in the table `arg`.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "shell/commands.h"
#include "shell/lua_modules.h"
#include "shell/lua_state.h"
#include "shell/repl.h"
#include "shell/run_args.h"
#include "shell/script_path.h"

namespace tp::shell {
namespace {

int run_main(int argc, char** argv) {
  bool interactive = false;
  std::vector<std::string> chunks;
  int i = 1;
  for (; i < argc && argv[i][0] == '-' && argv[i][1] != '\0'; ++i) {
    if (!std::strcmp(argv[i], "-i")) {
      interactive = true;
    } else if (!std::strcmp(argv[i], "-e") && i + 1 < argc) {
      chunks.push_back(argv[++i]);
    } else if (!std::strcmp(argv[i], "--")) {
      ++i;
      break;
    } else {
      std::fprintf(stderr, "taskphase run: unknown option '%s' (see taskphase run --help)\n",
                   argv[i]);
      return 2;
    }
  }
  if (i >= argc && chunks.empty()) {
    std::fprintf(stderr,
                 "taskphase run: missing script file (usage: taskphase run FILE.lua "
                 "[key=value ...])\n");
    return 2;
  }
  // A script given by name (`taskphase run temporal`) is looked up among the installed and the
  // source tree's scripts; arg[0] holds the path found.
  std::string script_path;
  if (i < argc) {
    script_path = resolve_script(argv[i]);
    if (script_path.empty()) {
      std::string dirs;
      for (const std::string& d : script_directories()) dirs += (dirs.empty() ? "" : ", ") + d;
      std::fprintf(stderr, "taskphase run: no script '%s' here or among the scripts in %s\n",
                   argv[i], dirs.c_str());
      return 2;
    }
    ++i;
  }
  const char* script = script_path.empty() ? nullptr : script_path.c_str();

  LuaState state = new_lua_state();
  lua_State* L = state.get();

  // arg[0] = script, arg.key = value, arg[1..] = positional arguments.
  lua_newtable(L);
  const int arg_idx = lua_gettop(L);
  lua_pushstring(L, script ? script : "");
  lua_rawseti(L, arg_idx, 0);
  RunArguments parsed;
  if (!set_run_arguments(L, arg_idx, std::vector<std::string>(argv + i, argv + argc), parsed)) {
    std::fprintf(stderr, "taskphase run: %s\n", parsed.error.c_str());
    return 2;
  }
  const int positional = parsed.positional;
  lua_setglobal(L, "arg");

  auto fail = [&](StateEnd how) {
    const char* msg = lua_tostring(L, -1);
    const std::string text = msg ? msg : "error";
    report_error(L);
    close_open_runs(L, how, text.substr(0, text.find("\nstack traceback:")));
    const int code = how == StateEnd::interrupted ? 130 : 1;
    // One rank of a data-parallel run: the others would wait for it in their next collective.
    abort_other_ranks(code);
    return code;
  };

  for (const std::string& chunk : chunks) {
    if (luaL_loadbuffer(L, chunk.data(), chunk.size(), "=(command line)") != LUA_OK) {
      return fail(StateEnd::failed);
    }
    if (protected_call(L, 0, 0) != LUA_OK) {
      return fail(last_call_interrupted() ? StateEnd::interrupted : StateEnd::failed);
    }
  }
  if (script) {
    if (luaL_loadfile(L, script) != LUA_OK) return fail(StateEnd::failed);
    // The positional arguments are also the chunk's `...`.
    lua_getglobal(L, "arg");
    for (int k = 1; k <= positional; ++k) lua_rawgeti(L, -k, k);
    lua_remove(L, -positional - 1);
    if (protected_call(L, positional, 0) != LUA_OK) {
      const bool interrupted = last_call_interrupted();
      if (!interactive) return fail(interrupted ? StateEnd::interrupted : StateEnd::failed);
      report_error(L);
    }
  }
  if (interactive) return run_repl(L);
  close_open_runs(L, StateEnd::clean, "");
  return 0;
}

}  // namespace

extern const Command command_run{
    "run", "[-i] [-e CHUNK] FILE.lua|NAME [key=value ...] [positional ...]", "run a Lua script",
    "Runs FILE.lua in a Lua 5.4 state holding the `taskphase` table. A NAME that is not a file\n"
    "(`taskphase run temporal domain=tank`) is one of the project's scripts: NAME or NAME.lua in\n"
    "the installed share/taskphase/scripts beside the binary, else in the source tree it was\n"
    "built from.\n\n"
    "arguments:\n"
    "  key=value     reaches the script as arg.key; values that read as numbers become numbers,\n"
    "                true/false become booleans, anything else stays a string. Dotted keys nest:\n"
    "                ppo.lr=3e-4 sets arg.ppo.lr. A key given twice is an error.\n"
    "  positional    other arguments are arg[1], arg[2], ... and the script's `...`;\n"
    "                arg[0] is the script path.\n"
    "options:\n"
    "  -i            after the script (even if it failed), start the interactive shell\n"
    "  -e CHUNK      run the Lua code CHUNK before the script (may be repeated; with -e the\n"
    "                script is optional)\n\n"
    "exit status: 0 on success, 1 if the script raised an error (reported as file:line: message\n"
    "with a traceback), 2 for bad command-line arguments, 130 if interrupted by Ctrl-C/SIGTERM.\n"
    "Runs of the results store that the script left open are closed as finished after a clean\n"
    "end, failed (with the error text) after an error, interrupted after Ctrl-C.\n",
    run_main};

}  // namespace tp::shell
