// Lua userdata for float arrays: indexing, row views, length, printing, conversion to tables.
#include "shell/lua_array.h"

#include <cmath>
#include <new>
#include <sstream>

#include "shell/lua_util.h"

namespace tp::lua {
namespace {

constexpr const char* kMeta = "taskphase.Array";

std::string shape_text(const std::vector<int>& shape) {
  std::string s;
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? "x" : "") + std::to_string(shape[i]);
  return s.empty() ? "scalar" : s;
}

Array& check(lua_State* L, int idx) {
  return *static_cast<Array*>(luaL_checkudata(L, idx, kMeta));
}

Array& push_view(lua_State* L, const Array& parent, size_t offset, std::vector<int> shape) {
  void* mem = lua_newuserdatauv(L, sizeof(Array), 0);
  Array* a = new (mem) Array{parent.data, offset, std::move(shape)};
  luaL_setmetatable(L, kMeta);
  return *a;
}

lua_Integer check_index(lua_State* L, const Array& a, int idx) {
  const lua_Integer i = luaL_checkinteger(L, idx);
  const int len = a.shape.empty() ? 0 : a.shape[0];
  if (i < 1 || i > len) {
    luaL_error(L, "array index %d out of range [1, %d] (shape %s)", static_cast<int>(i), len,
               shape_text(a.shape).c_str());
  }
  return i;
}

int a_index(lua_State* L) {
  Array& a = check(L, 1);
  if (lua_type(L, 2) == LUA_TNUMBER) {
    const lua_Integer i = check_index(L, a, 2);
    if (a.shape.size() == 1) {
      lua_pushnumber(L, a.ptr()[i - 1]);
      return 1;
    }
    std::vector<int> sub(a.shape.begin() + 1, a.shape.end());
    size_t stride = 1;
    for (int d : sub) stride *= static_cast<size_t>(d);
    push_view(L, a, a.offset + static_cast<size_t>(i - 1) * stride, std::move(sub));
    return 1;
  }
  const char* key = luaL_checkstring(L, 2);
  if (std::string(key) == "shape") {
    lua_createtable(L, static_cast<int>(a.shape.size()), 0);
    for (size_t k = 0; k < a.shape.size(); ++k) {
      lua_pushinteger(L, a.shape[k]);
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    return 1;
  }
  luaL_getmetatable(L, kMeta);
  lua_getfield(L, -1, key);  // methods live in the metatable
  return 1;
}

int a_newindex(lua_State* L) {
  Array& a = check(L, 1);
  if (a.shape.size() != 1) {
    return luaL_error(
        L, "assign to an element of a 1-D array (this one has shape %s; index rows first)",
        shape_text(a.shape).c_str());
  }
  const lua_Integer i = check_index(L, a, 2);
  a.ptr()[i - 1] = static_cast<float>(luaL_checknumber(L, 3));
  return 0;
}

int a_len(lua_State* L) {
  Array& a = check(L, 1);
  lua_pushinteger(L, a.shape.empty() ? 0 : a.shape[0]);
  return 1;
}

void push_table(lua_State* L, const float* p, const std::vector<int>& shape, size_t dim) {
  const int n = shape[dim];
  lua_createtable(L, n, 0);
  size_t stride = 1;
  for (size_t k = dim + 1; k < shape.size(); ++k) stride *= static_cast<size_t>(shape[k]);
  for (int i = 0; i < n; ++i) {
    if (dim + 1 == shape.size()) {
      lua_pushnumber(L, p[i]);
    } else {
      push_table(L, p + static_cast<size_t>(i) * stride, shape, dim + 1);
    }
    lua_rawseti(L, -2, i + 1);
  }
}

int a_totable(lua_State* L) {
  Array& a = check(L, 1);
  if (a.shape.empty()) {
    lua_newtable(L);
    return 1;
  }
  push_table(L, a.ptr(), a.shape, 0);
  return 1;
}

int a_size(lua_State* L) {
  lua_pushinteger(L, static_cast<lua_Integer>(check(L, 1).size()));
  return 1;
}

int a_sum(lua_State* L) {
  Array& a = check(L, 1);
  double s = 0.0;
  const float* p = a.ptr();
  for (size_t k = 0; k < a.size(); ++k) s += p[k];
  lua_pushnumber(L, s);
  return 1;
}

int a_copy(lua_State* L) {
  Array& a = check(L, 1);
  push_array(L, a.shape, a.ptr());
  return 1;
}

int a_tostring(lua_State* L) {
  Array& a = check(L, 1);
  std::ostringstream os;
  os << "Array(" << shape_text(a.shape) << ")[";
  const size_t n = a.size(), shown = n < 8 ? n : 8;
  for (size_t k = 0; k < shown; ++k) os << (k ? ", " : "") << a.ptr()[k];
  if (shown < n) os << ", ...";
  os << "]";
  lua_pushstring(L, os.str().c_str());
  return 1;
}

int a_gc(lua_State* L) {
  check(L, 1).~Array();
  return 0;
}

// taskphase.array(table_or_rows[, shape]): builds an array from nested or flat tables.
int l_array(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const int rows = static_cast<int>(lua_rawlen(L, 1));
  if (rows == 0) return luaL_error(L, "taskphase.array: empty table");
  lua_rawgeti(L, 1, 1);
  const bool nested = lua_istable(L, -1);
  const int cols = nested ? static_cast<int>(lua_rawlen(L, -1)) : 1;
  lua_pop(L, 1);
  std::vector<int> shape = nested ? std::vector<int>{rows, cols} : std::vector<int>{rows};
  Array& a = push_array(L, shape);
  read_matrix(L, 1, nested ? rows : 1, nested ? cols : rows, a.ptr(), "taskphase.array");
  return 1;
}

}  // namespace

Array& push_array(lua_State* L, std::vector<int> shape) {
  size_t n = 1;
  for (int d : shape) n *= static_cast<size_t>(d);
  void* mem = lua_newuserdatauv(L, sizeof(Array), 0);
  Array* a = new (mem) Array{std::make_shared<std::vector<float>>(n, 0.0f), 0, std::move(shape)};
  luaL_setmetatable(L, kMeta);
  return *a;
}

Array& push_array(lua_State* L, std::vector<int> shape, const float* values) {
  Array& a = push_array(L, std::move(shape));
  std::copy(values, values + a.size(), a.ptr());
  return a;
}

Array* test_array(lua_State* L, int idx) {
  return static_cast<Array*>(luaL_testudata(L, idx, kMeta));
}

void read_matrix(lua_State* L, int idx, int rows, int cols, float* out, const char* what) {
  idx = lua_absindex(L, idx);
  const size_t want = static_cast<size_t>(rows) * cols;
  if (Array* a = test_array(L, idx)) {
    if (a->size() != want) {
      luaL_error(L, "%s: expected %dx%d values, got an array of shape %s", what, rows, cols,
                 shape_text(a->shape).c_str());
    }
    std::copy(a->ptr(), a->ptr() + want, out);
    return;
  }
  if (!lua_istable(L, idx)) {
    luaL_error(L, "%s: expected a %dx%d array or table, got %s", what, rows, cols,
               luaL_typename(L, idx));
  }
  const size_t len = lua_rawlen(L, idx);
  lua_rawgeti(L, idx, 1);
  const bool nested = lua_istable(L, -1);
  lua_pop(L, 1);
  if (!nested) {
    if (len != want) {
      luaL_error(L, "%s: expected %dx%d values, got a flat table of %d", what, rows, cols,
                 static_cast<int>(len));
    }
    for (size_t k = 0; k < want; ++k) {
      lua_rawgeti(L, idx, static_cast<lua_Integer>(k + 1));
      if (!lua_isnumber(L, -1)) luaL_error(L, "%s: entry %d is not a number", what, int(k + 1));
      out[k] = static_cast<float>(lua_tonumber(L, -1));
      lua_pop(L, 1);
    }
    return;
  }
  if (len != static_cast<size_t>(rows)) {
    luaL_error(L, "%s: expected %d rows of %d values, got %d rows", what, rows, cols,
               static_cast<int>(len));
  }
  for (int r = 0; r < rows; ++r) {
    lua_rawgeti(L, idx, r + 1);
    const int row = lua_gettop(L);
    if (Array* a = test_array(L, row)) {
      if (a->size() != static_cast<size_t>(cols)) {
        luaL_error(L, "%s: row %d has %d values, expected %d", what, r + 1, int(a->size()), cols);
      }
      std::copy(a->ptr(), a->ptr() + cols, out + static_cast<size_t>(r) * cols);
    } else {
      if (!lua_istable(L, row) || lua_rawlen(L, row) != static_cast<size_t>(cols)) {
        luaL_error(L, "%s: row %d must be a table of %d numbers", what, r + 1, cols);
      }
      for (int c = 0; c < cols; ++c) {
        lua_rawgeti(L, row, c + 1);
        if (!lua_isnumber(L, -1))
          luaL_error(L, "%s: entry [%d][%d] is not a number", what, r + 1, c + 1);
        out[static_cast<size_t>(r) * cols + c] = static_cast<float>(lua_tonumber(L, -1));
        lua_pop(L, 1);
      }
    }
    lua_pop(L, 1);
  }
}

void open_array_module(lua_State* L) {
  if (luaL_newmetatable(L, kMeta)) {
    const luaL_Reg meta[] = {{"__index", a_index}, {"__newindex", a_newindex},
                             {"__len", a_len},     {"__tostring", a_tostring},
                             {"__gc", a_gc},       {"totable", a_totable},
                             {"size", a_size},     {"sum", a_sum},
                             {"copy", a_copy},     {nullptr, nullptr}};
    luaL_setfuncs(L, meta, 0);
  }
  lua_pop(L, 1);
  push_taskphase_table(L);
  TP_LUA_FIELD(L, "array", l_array);
  lua_pop(L, 1);
}

}  // namespace tp::lua
