// The key=value command line of `taskphase run`: arguments into the script's table `arg`.
#pragma once

#include <lua.hpp>

#include <string>
#include <vector>

namespace tp::shell {

struct RunArguments {
  int positional = 0;  // how many arguments went to arg[1..]
  std::string error;   // why the arguments were refused (set when set_run_arguments is false)
};

// Sets arg.key = value for every key=value argument into the table at `tidx` (numbers become
// numbers, true/false booleans, dotted keys nest) and every other argument as arg[1], arg[2], ...
// Returns false, with out.error naming the argument, for a bad key, a key given twice or a key
// that conflicts with a nested one; the table may then hold the arguments before it.
bool set_run_arguments(lua_State* L, int tidx, const std::vector<std::string>& args,
                       RunArguments& out);

}  // namespace tp::shell
