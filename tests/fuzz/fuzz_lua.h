// Shared driver of the Lua-level harnesses: one taskphase Lua state, a setup chunk, then one call
// of a Lua function per input with the input as a string.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "shell/lua_state.h"

namespace tp::fuzz {

// Runs `setup` once (it must define the global function `fuzz_one(input)`), then calls
// fuzz_one(input) for every input. A Lua error is an expected outcome of hostile input; a crash,
// a sanitizer report or a hang is a finding. The state lives for the whole process, as
// libFuzzer runs millions of inputs and a fresh state per input would dominate the time.
inline void run_lua_input(const char* setup, const uint8_t* data, size_t size) {
  static lua_State* L = [setup] {
    // Buffers sized from the input are refused above this (core/memory_limit.h), well inside
    // libFuzzer's -rss_limit_mb=2048 with the sanitizers' overhead, so a saved state that orders
    // gigabytes is an error to the harness, as it is to a user, not an out-of-memory finding.
    setenv("TASKPHASE_MEMORY_MB", "512", 0);
    lua_State* s = shell::new_lua_state().release();
    if (luaL_dostring(s, setup) != LUA_OK) {
      std::fprintf(stderr, "fuzz setup failed: %s\n", lua_tostring(s, -1));
      std::abort();
    }
    return s;
  }();
  lua_settop(L, 0);
  lua_getglobal(L, "fuzz_one");
  lua_pushlstring(L, reinterpret_cast<const char*>(data), size);
  if (lua_pcall(L, 1, 0, 0) != LUA_OK) {
    // Every refusal must say something: an empty or non-string error is no help to a user.
    const char* msg = lua_tostring(L, -1);
    if (!msg || !*msg) {
      std::fprintf(stderr, "a Lua error without a message\n");
      std::abort();
    }
    // TP_FUZZ_VERBOSE=1 shows why each input was refused (to check that seeds are accepted).
    if (std::getenv("TP_FUZZ_VERBOSE")) std::fprintf(stderr, "refused: %s\n", msg);
  }
  lua_settop(L, 0);
  // Keep memory flat across millions of inputs.
  lua_gc(L, LUA_GCCOLLECT);
}

}  // namespace tp::fuzz
