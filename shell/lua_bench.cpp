// Lua binding of the limits a training run is measured against: taskphase.bench.stepping (the
// environment alone) and taskphase.bench.blas (the matrix products alone).
//
// A thin translation for scripts/bench_train.lua, which turns the two rates into the limit of a
// preset (docs/benchmarks.md).
#include <memory>
#include <string>
#include <vector>

#include "batch/stepping_rate.h"
#include "batch/thread_pool.h"
#include "batch/vec_env.h"
#include "engine/registry.h"
#include "bench/timing/ppo_bench.h"
#include "shell/lua_modules.h"
#include "shell/lua_util.h"

namespace tp::lua {
namespace {

// ---- taskphase.bench.stepping(domain, {n=, threads=, seed=, policy=, seconds=, <options>}) ----
// -> {env_steps_per_s=, steps=, seconds=, policy_share=}
int l_stepping(lua_State* L) {
  const std::string name = luaL_checkstring(L, 1);
  Config cfg = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  const int n = static_cast<int>(cfg.integer("n", 1, 1, 1 << 20));
  const uint64_t seed = static_cast<uint64_t>(cfg.integer("seed", 1, 0, (int64_t(1) << 53)));
  const int threads = static_cast<int>(cfg.integer("threads", 1, 1, 256));
  const double seconds = cfg.number("seconds", 2.0, 0.01, 3600.0);
  const std::string policy = cfg.text("policy", "random");
  if (!is_builtin_policy_name(policy))
    luaL_error(L, "taskphase.bench.stepping: policy = '%s'; choose %s", policy.c_str(),
               builtin_policy_names());
  VecEnv env(make_domain(name, n, cfg), seed, threads);
  const SteppingRate r =
      measure_stepping_rate(env, builtin_policy_from_name(policy), seed, seconds);
  lua_createtable(L, 0, 4);
  lua_pushnumber(L, r.steps_per_s());
  lua_setfield(L, -2, "env_steps_per_s");
  lua_pushinteger(L, static_cast<lua_Integer>(r.steps));
  lua_setfield(L, -2, "steps");
  lua_pushnumber(L, r.seconds);
  lua_setfield(L, -2, "seconds");
  lua_pushnumber(L, r.seconds > 0 ? r.policy_seconds / r.seconds : 0.0);
  lua_setfield(L, -2, "policy_share");
  return 1;
}

// ---- taskphase.bench.blas{nets = {{in, h1, ..., out}, ...}, batch=, threads=, reps=} ----
// -> GFLOP/s of the networks' forward products alone (learners/ppo_bench.h blas_mlp_gflops)
int l_blas(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  // Every option but `nets` (a list of lists, which a Config does not hold) goes through Config,
  // so ranges and unknown keys are checked and named as everywhere else.
  lua_newtable(L);
  const int opts = lua_gettop(L);
  lua_pushnil(L);
  while (lua_next(L, 1) != 0) {
    if (lua_type(L, -2) == LUA_TSTRING && std::string(lua_tostring(L, -2)) == "nets") {
      lua_pop(L, 1);
      continue;
    }
    lua_pushvalue(L, -2);
    lua_insert(L, -2);
    lua_settable(L, opts);
  }
  const Config cfg = config_from_table(L, opts);
  lua_pop(L, 1);
  const int batch = static_cast<int>(cfg.integer("batch", 2048, 1, 1 << 20));
  const int threads = static_cast<int>(cfg.integer("threads", 1, 1, 256));
  const int reps = static_cast<int>(cfg.integer("reps", 5, 1, 1000));
  cfg.reject_unknown("taskphase.bench.blas");
  std::vector<std::vector<int>> nets;
  lua_getfield(L, 1, "nets");
  if (!lua_istable(L, -1))
    luaL_error(L, "taskphase.bench.blas: nets must be a list of width lists, e.g. {{64, 512, 3}}");
  for (lua_Integer k = 1; k <= luaL_len(L, -1); ++k) {
    lua_rawgeti(L, -1, k);
    if (!lua_istable(L, -1)) luaL_error(L, "taskphase.bench.blas: nets[%d] is not a list", int(k));
    std::vector<int> dims;
    for (lua_Integer j = 1; j <= luaL_len(L, -1); ++j) {
      lua_rawgeti(L, -1, j);
      if (!lua_isinteger(L, -1))
        luaL_error(L, "taskphase.bench.blas: nets[%d][%d] is not an integer", int(k), int(j));
      dims.push_back(int(lua_tointeger(L, -1)));
      lua_pop(L, 1);
    }
    nets.push_back(std::move(dims));
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  ThreadPool pool(threads);
  lua_pushnumber(L, blas_mlp_gflops(nets, batch, pool, reps));
  return 1;
}

}  // namespace
}  // namespace tp::lua

namespace tp::shell {

void open_bench_module(lua_State* L) {
  using namespace tp::lua;
  push_taskphase_table(L);
  lua_newtable(L);
  TP_LUA_FIELD(L, "stepping", l_stepping);
  TP_LUA_FIELD(L, "blas", l_blas);
  lua_setfield(L, -2, "bench");
  lua_pop(L, 1);
}

}  // namespace tp::shell
