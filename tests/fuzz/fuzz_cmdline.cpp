// Fuzz harness: the key=value arguments of `taskphase run` (NUL-separated in the input).
#include <cstdint>
#include <string>
#include <vector>

#include "shell/lua_state.h"
#include "shell/run_args.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static lua_State* L = luaL_newstate();
  std::vector<std::string> args(1);
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == 0) {
      args.emplace_back();
    } else {
      args.back() += static_cast<char>(data[i]);
    }
  }
  lua_settop(L, 0);
  lua_newtable(L);
  tp::shell::RunArguments parsed;
  tp::shell::set_run_arguments(L, 1, args, parsed);
  lua_settop(L, 0);
  lua_gc(L, LUA_GCCOLLECT);
  return 0;
}
