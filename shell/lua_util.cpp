// Implementation of the Lua binding helpers.
#include "shell/lua_util.h"

#include <cmath>
#include <vector>

namespace tp::lua {
namespace {

void add_value(lua_State* L, Config& out, const std::string& key, int vidx) {
  vidx = lua_absindex(L, vidx);
  switch (lua_type(L, vidx)) {
    case LUA_TBOOLEAN:
      out.set(key, static_cast<bool>(lua_toboolean(L, vidx)));
      return;
    case LUA_TNUMBER:
      out.set(key, static_cast<double>(lua_tonumber(L, vidx)));
      return;
    case LUA_TSTRING:
      out.set(key, std::string(lua_tostring(L, vidx)));
      return;
    case LUA_TTABLE: {
      const lua_Integer len = static_cast<lua_Integer>(lua_rawlen(L, vidx));
      if (len > 0) {  // an array of numbers
        std::vector<double> xs;
        for (lua_Integer i = 1; i <= len; ++i) {
          lua_rawgeti(L, vidx, i);
          if (!lua_isnumber(L, -1)) {
            lua_pop(L, 1);
            luaL_error(L, "config key '%s'[%d] must be a number", key.c_str(), static_cast<int>(i));
          }
          xs.push_back(lua_tonumber(L, -1));
          lua_pop(L, 1);
        }
        out.set(key, xs);
        return;
      }
      // A nested table of options: flatten with dots.
      lua_pushnil(L);
      while (lua_next(L, vidx) != 0) {
        if (lua_type(L, -2) != LUA_TSTRING) {
          luaL_error(L, "config key '%s' has a non-string key inside", key.c_str());
        }
        add_value(L, out, key + "." + lua_tostring(L, -2), -1);
        lua_pop(L, 1);
      }
      return;
    }
    default:
      luaL_error(L, "config key '%s' has unsupported type %s", key.c_str(), luaL_typename(L, vidx));
  }
}

}  // namespace

Config config_from_table(lua_State* L, int idx) {
  Config out;
  if (lua_isnoneornil(L, idx)) return out;
  idx = lua_absindex(L, idx);
  luaL_checktype(L, idx, LUA_TTABLE);
  lua_pushnil(L);
  while (lua_next(L, idx) != 0) {
    if (lua_type(L, -2) != LUA_TSTRING) {
      luaL_error(L, "option tables take string keys (got a %s key)", luaL_typename(L, -2));
    }
    add_value(L, out, lua_tostring(L, -2), -1);
    lua_pop(L, 1);
  }
  return out;
}

void push_config(lua_State* L, const Config& config) {
  lua_createtable(L, 0, static_cast<int>(config.values().size()));
  for (const auto& [k, v] : config.values()) {
    switch (v.index()) {
      case 0:
        lua_pushboolean(L, std::get<bool>(v));
        break;
      case 1: {
        const double d = std::get<double>(v);
        if (std::floor(d) == d && std::fabs(d) < 9e15) {
          lua_pushinteger(L, static_cast<lua_Integer>(d));
        } else {
          lua_pushnumber(L, d);
        }
        break;
      }
      case 2:
        lua_pushstring(L, std::get<std::string>(v).c_str());
        break;
      default: {
        const auto& xs = std::get<std::vector<double>>(v);
        lua_createtable(L, static_cast<int>(xs.size()), 0);
        for (size_t i = 0; i < xs.size(); ++i) {
          lua_pushnumber(L, xs[i]);
          lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
        }
      }
    }
    lua_setfield(L, -2, k.c_str());
  }
}

bool has_field(lua_State* L, int idx, const char* key) {
  if (!lua_istable(L, idx)) return false;
  const int t = lua_getfield(L, idx, key);
  lua_pop(L, 1);
  return t != LUA_TNIL;
}

void push_taskphase_table(lua_State* L) {
  if (lua_getglobal(L, "taskphase") != LUA_TTABLE) {
    lua_pop(L, 1);
    lua_newtable(L);
    lua_pushvalue(L, -1);
    lua_setglobal(L, "taskphase");
  }
}

}  // namespace tp::lua
