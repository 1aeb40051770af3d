// The key=value command line of `taskphase run` (shell/run_args.h).
#include "shell/run_args.h"

namespace tp::shell {
namespace {

bool valid_key(const std::string& k) {
  if (k.empty()) return false;
  bool start = true;
  for (char c : k) {
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    const bool digit = c >= '0' && c <= '9';
    if (c == '.') {
      if (start) return false;
      start = true;
      continue;
    }
    if (start ? !alpha : !(alpha || digit)) return false;
    start = false;
  }
  return !start;
}

// Pushes the value text of a key=value argument: numbers as numbers, true/false as booleans.
void push_argument_value(lua_State* L, const std::string& v) {
  if (v == "true" || v == "false") {
    lua_pushboolean(L, v == "true");
  } else if (v.empty() || lua_stringtonumber(L, v.c_str()) == 0) {
    lua_pushlstring(L, v.data(), v.size());
  }
}

// Sets arg[a][b][c] = value for key "a.b.c" (the table `arg` is at `tidx`). Returns an error
// message, empty on success.
std::string set_argument(lua_State* L, int tidx, const std::string& key, const std::string& value) {
  lua_pushvalue(L, tidx);
  size_t start = 0;
  for (;;) {
    const size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? dot : dot - start);
    if (dot == std::string::npos) {
      if (lua_getfield(L, -1, part.c_str()) != LUA_TNIL) {
        lua_pop(L, 2);
        return "argument '" + key + "' is given twice";
      }
      lua_pop(L, 1);
      push_argument_value(L, value);
      lua_setfield(L, -2, part.c_str());
      lua_pop(L, 1);
      return "";
    }
    const int t = lua_getfield(L, -1, part.c_str());
    if (t == LUA_TNIL) {
      lua_pop(L, 1);
      lua_newtable(L);
      lua_pushvalue(L, -1);
      lua_setfield(L, -3, part.c_str());
    } else if (t != LUA_TTABLE) {
      lua_pop(L, 2);
      return "argument '" + key + "' conflicts with '" + key.substr(0, dot) + "'";
    }
    lua_remove(L, -2);
    start = dot + 1;
  }
}

}  // namespace

bool set_run_arguments(lua_State* L, int tidx, const std::vector<std::string>& args,
                       RunArguments& out) {
  tidx = lua_absindex(L, tidx);
  out = RunArguments{};
  for (const std::string& a : args) {
    const auto eq = a.find('=');
    if (eq == std::string::npos) {
      push_argument_value(L, a);
      lua_rawseti(L, tidx, ++out.positional);
      continue;
    }
    const std::string key = a.substr(0, eq);
    if (!valid_key(key)) {
      out.error = "bad argument '" + a + "': keys are names such as lr or ppo.lr";
      return false;
    }
    out.error = set_argument(L, tidx, key, a.substr(eq + 1));
    if (!out.error.empty()) return false;
  }
  return true;
}

}  // namespace tp::shell
