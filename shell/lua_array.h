// Batch arrays as Lua userdata: float tensors with a shape, row views, and table conversion.
#pragma once

#include <lua.hpp>

#include <memory>
#include <string>
#include <vector>

namespace tp::lua {

// A view into shared float storage. Indexing a 2-D array with i gives row i as a 1-D view that
// shares storage, so `obs[3][5]` reads without copying and `act[2][1] = 0.5` writes in place.
struct Array {
  std::shared_ptr<std::vector<float>> data;
  size_t offset = 0;
  std::vector<int> shape;

  size_t size() const {
    size_t s = 1;
    for (int d : shape) s *= static_cast<size_t>(d);
    return s;
  }
  float* ptr() { return data->data() + offset; }
  const float* ptr() const { return data->data() + offset; }
};

// Pushes a new zero-filled array of the given shape and returns it.
Array& push_array(lua_State* L, std::vector<int> shape);
// Pushes an array holding a copy of `values` with the given shape.
Array& push_array(lua_State* L, std::vector<int> shape, const float* values);
Array* test_array(lua_State* L, int idx);

// Reads a [rows x cols] matrix from an Array of that shape (or of rows*cols entries), a Lua table
// of `rows` tables of `cols` numbers, or a flat table of rows*cols numbers (a single row may be
// given as a flat table when rows == 1). Raises a Lua error naming `what` and both shapes
// otherwise.
void read_matrix(lua_State* L, int idx, int rows, int cols, float* out, const char* what);

void open_array_module(lua_State* L);

}  // namespace tp::lua
