// taskphase.make / env methods / taskphase.evaluate: the batched core seen from Lua.
#include "shell/lua_env.h"

#include <algorithm>
#include <cmath>
#include <new>
#include <thread>
#include <vector>

#include "batch/evaluate.h"
#include "engine/registry.h"
#include "shell/lua_array.h"
#include "shell/lua_modules.h"
#include "shell/lua_util.h"

namespace tp::lua {
namespace {

constexpr const char* kEnvMeta = "taskphase.Env";

std::vector<PolicyResolver>& resolvers() {
  static std::vector<PolicyResolver> r;
  return r;
}

int default_threads() {
  const unsigned hw = std::thread::hardware_concurrency();
  return static_cast<int>(std::clamp(hw, 1u, 64u));
}

void push_space(lua_State* L, const BoxSpace& s) {
  lua_createtable(L, 0, 3);
  lua_createtable(L, static_cast<int>(s.shape.size()), 0);
  for (size_t k = 0; k < s.shape.size(); ++k) {
    lua_pushinteger(L, s.shape[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  lua_setfield(L, -2, "shape");
  push_array(L, {s.dim()}, s.low.data());
  lua_setfield(L, -2, "low");
  push_array(L, {s.dim()}, s.high.data());
  lua_setfield(L, -2, "high");
}

// ---- taskphase.make(name, {n=, seed=, threads=, <domain options>}) ----
int l_make(lua_State* L) {
  const std::string name = luaL_checkstring(L, 1);
  Config cfg = config_from_table(L, 2);
  const int n = static_cast<int>(cfg.integer("n", 1, 1, 1 << 20));
  const uint64_t seed = static_cast<uint64_t>(cfg.integer("seed", 1, 0, (int64_t(1) << 53)));
  const int threads = static_cast<int>(cfg.integer("threads", default_threads(), 1, 256));
  auto env = std::make_unique<VecEnv>(make_domain(name, n, cfg), seed, threads);
  void* mem = lua_newuserdatauv(L, sizeof(LuaEnv), 0);
  new (mem) LuaEnv{std::move(env), name, cfg};
  luaL_setmetatable(L, kEnvMeta);
  return 1;
}

int e_reset(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  if (lua_isnoneornil(L, 2)) {
    e.env->reset();
  } else {
    const lua_Integer s = luaL_checkinteger(L, 2);
    if (s < 0) return luaL_error(L, "env:reset: seed must be >= 0 (got %d)", static_cast<int>(s));
    e.env->reset(static_cast<uint64_t>(s));
  }
  push_array(L, {e.env->size(), e.env->obs_dim()}, e.env->obs());
  return 1;
}

int e_step(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  VecEnv& env = *e.env;
  std::vector<float> act(static_cast<size_t>(env.size()) * env.act_dim());
  read_matrix(L, 2, env.size(), env.act_dim(), act.data(), "env:step actions");
  env.step(act.data());
  push_array(L, {env.size(), env.obs_dim()}, env.obs());
  push_array(L, {env.size()}, env.reward());
  std::vector<float> term(env.size()), trunc(env.size());
  for (int i = 0; i < env.size(); ++i) {
    term[i] = env.terminated()[i];
    trunc[i] = env.truncated()[i];
  }
  push_array(L, {env.size()}, term.data());
  push_array(L, {env.size()}, trunc.data());
  return 4;
}

int e_demonstrator(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  Array& a = push_array(L, {e.env->size(), e.env->act_dim()});
  e.env->demonstrate(a.ptr());
  return 1;
}

int e_obs(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  push_array(L, {e.env->size(), e.env->obs_dim()}, e.env->obs());
  return 1;
}

int e_final_obs(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  push_array(L, {e.env->size(), e.env->obs_dim()}, e.env->final_obs());
  return 1;
}

int e_episodes(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  auto eps = e.env->take_episodes();
  lua_createtable(L, static_cast<int>(eps.size()), 0);
  for (size_t k = 0; k < eps.size(); ++k) {
    push_episode(L, e.env->spec(), eps[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  return 1;
}

int e_spaces(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  lua_createtable(L, 0, 2);
  push_space(L, e.env->spec().observation);
  lua_setfield(L, -2, "observation");
  push_space(L, e.env->spec().action);
  lua_setfield(L, -2, "action");
  return 1;
}

int e_config(lua_State* L) {
  push_config(L, check_env(L, 1).config);
  return 1;
}

int check_instance(lua_State* L, LuaEnv& e, int idx) {
  const lua_Integer i = luaL_checkinteger(L, idx);
  if (i < 1 || i > e.env->size()) {
    luaL_error(L, "instance %d is out of range [1, %d]", static_cast<int>(i), e.env->size());
  }
  return static_cast<int>(i - 1);
}

int e_set_param(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  const std::string key = luaL_checkstring(L, 3);
  const double value =
      lua_isboolean(L, 4) ? (lua_toboolean(L, 4) ? 1.0 : 0.0) : luaL_checknumber(L, 4);
  if (lua_type(L, 2) == LUA_TSTRING && std::string(lua_tostring(L, 2)) == "all") {
    for (int i = 0; i < e.env->size(); ++i) e.env->domain().set_param(i, key, value);
  } else {
    e.env->domain().set_param(check_instance(L, e, 2), key, value);
  }
  return 0;
}

int e_get_param(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  const int i = check_instance(L, e, 2);
  lua_pushnumber(L, e.env->domain().get_param(i, luaL_checkstring(L, 3)));
  return 1;
}

int e_params(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  auto names = e.env->domain().param_names();
  lua_createtable(L, static_cast<int>(names.size()), 0);
  for (size_t k = 0; k < names.size(); ++k) {
    lua_pushstring(L, names[k].c_str());
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  return 1;
}

int e_get_state(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  auto bytes = e.env->domain().get_state(check_instance(L, e, 2));
  lua_pushlstring(L, reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return 1;
}

int e_set_state(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  const int i = check_instance(L, e, 2);
  size_t len = 0;
  const char* s = luaL_checklstring(L, 3, &len);
  e.env->domain().set_state(i, std::vector<uint8_t>(s, s + len));
  return 0;
}

int e_save_state(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  auto bytes = e.env->save_state();
  lua_pushlstring(L, reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return 1;
}

int e_load_state(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  size_t len = 0;
  const char* s = luaL_checklstring(L, 2, &len);
  e.env->load_state(std::vector<uint8_t>(s, s + len));
  return 0;
}

int e_index(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  const std::string key = luaL_checkstring(L, 2);
  if (key == "n") {
    lua_pushinteger(L, e.env->size());
  } else if (key == "obs_dim") {
    lua_pushinteger(L, e.env->obs_dim());
  } else if (key == "act_dim") {
    lua_pushinteger(L, e.env->act_dim());
  } else if (key == "name") {
    lua_pushstring(L, e.name.c_str());
  } else if (key == "seed") {
    lua_pushinteger(L, static_cast<lua_Integer>(e.env->seed()));
  } else if (key == "threads") {
    lua_pushinteger(L, e.env->threads());
  } else if (key == "max_episode_steps") {
    lua_pushinteger(L, e.env->spec().max_episode_steps);
  } else if (key == "total_steps") {
    lua_pushinteger(L, e.env->total_steps());
  } else if (key == "episode_keys") {
    const auto& keys = e.env->spec().episode_keys;
    lua_createtable(L, static_cast<int>(keys.size()), 0);
    for (size_t k = 0; k < keys.size(); ++k) {
      lua_pushstring(L, keys[k].c_str());
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
  } else {
    luaL_getmetatable(L, kEnvMeta);
    lua_getfield(L, -1, key.c_str());
  }
  return 1;
}

int e_tostring(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  lua_pushfstring(L, "Env(%s, n=%d, obs=%d, act=%d, threads=%d)", e.name.c_str(), e.env->size(),
                  e.env->obs_dim(), e.env->act_dim(), e.env->threads());
  return 1;
}

int e_gc(lua_State* L) {
  check_env(L, 1).~LuaEnv();
  return 0;
}

// ---- taskphase.evaluate(domain, {policy=, episodes=, seed=, threads=, deterministic=, config=})
// Episode j is the first episode of instance j of a batch seeded with `seed`, so a result never
// depends on the thread count or on how many episodes are requested alongside it.
int l_evaluate(lua_State* L) {
  const std::string name = luaL_checkstring(L, 1);
  if (!lua_isnoneornil(L, 2)) luaL_checktype(L, 2, LUA_TTABLE);
  // `policy` and `config` are read separately: they are not plain options.
  int policy_idx = 0;
  Config domain_cfg;
  Config cfg;
  if (lua_istable(L, 2)) {
    lua_pushnil(L);
    while (lua_next(L, 2) != 0) {
      if (lua_type(L, -2) != LUA_TSTRING)
        return luaL_error(L, "taskphase.evaluate: options take string keys");
      const std::string key = lua_tostring(L, -2);
      if (key == "policy") {
        // read below
      } else if (key == "config") {
        domain_cfg = config_from_table(L, lua_gettop(L));
      } else {
        lua_pushvalue(L, -2);
        lua_insert(L, -2);
        lua_newtable(L);
        lua_insert(L, -3);
        lua_settable(L, -3);  // {key = value}
        Config one = config_from_table(L, -1);
        for (const auto& [k, v] : one.values()) cfg.set(k, v);
      }
      lua_pop(L, 1);
    }
    if (lua_getfield(L, 2, "policy") != LUA_TNIL) {
      policy_idx = lua_gettop(L);
    } else {
      lua_pop(L, 1);
    }
  }
  const EvaluateDef def = read_evaluate_def(cfg, default_threads());
  cfg.reject_unknown("taskphase.evaluate");

  const DomainMaker domain = [&](int n) { return make_domain(name, n, domain_cfg); };
  Evaluation ev;
  const bool builtin = policy_idx == 0 || (lua_type(L, policy_idx) == LUA_TSTRING &&
                                           is_builtin_policy_name(lua_tostring(L, policy_idx)));
  if (builtin) {
    const std::string p = policy_idx ? lua_tostring(L, policy_idx) : "demonstrator";
    ev = evaluate(domain, def, builtin_policy_from_name(p));
  } else {
    ev = evaluate(domain, def, [&](VecEnv& env) -> std::shared_ptr<BatchPolicy> {
      for (auto& r : resolvers())
        if (auto policy = r(L, policy_idx, env)) return policy;
      if (lua_type(L, policy_idx) == LUA_TSTRING)
        luaL_error(L, "taskphase.evaluate: policy '%s' is not %s, nor a loadable checkpoint",
                   lua_tostring(L, policy_idx), builtin_policy_names());
      luaL_error(L, "taskphase.evaluate: 'policy' must be %s, an agent or a checkpoint",
                 builtin_policy_names());
      return nullptr;
    });
  }
  const int n = static_cast<int>(ev.episodes.size());
  lua_createtable(L, n, 0);
  for (int i = 0; i < n; ++i) {
    push_episode(L, ev.episode_keys, ev.episodes[i]);
    lua_pushinteger(L, static_cast<lua_Integer>(def.seed));
    lua_setfield(L, -2, "seed");
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

int l_domains(lua_State* L) {
  auto names = domain_names();
  lua_createtable(L, static_cast<int>(names.size()), 0);
  for (size_t k = 0; k < names.size(); ++k) {
    lua_pushstring(L, names[k].c_str());
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  return 1;
}

}  // namespace

void push_episode(lua_State* L, const DomainSpec& spec, const EpisodeRecord& r) {
  push_episode(L, spec.episode_keys, r);
}

void push_episode(lua_State* L, const std::vector<std::string>& keys, const EpisodeRecord& r) {
  lua_createtable(L, 0, 6 + static_cast<int>(r.info.size()));
  lua_pushinteger(L, r.instance + 1);
  lua_setfield(L, -2, "instance");
  lua_pushinteger(L, r.episode);
  lua_setfield(L, -2, "episode");
  lua_pushnumber(L, r.ret);
  lua_setfield(L, -2, "return");
  lua_pushinteger(L, r.length);
  lua_setfield(L, -2, "length");
  lua_pushboolean(L, r.terminated);
  lua_setfield(L, -2, "terminated");
  for (size_t k = 0; k < r.info.size() && k < keys.size(); ++k) {
    const double v = r.info[k];
    if (std::floor(v) == v && std::fabs(v) < 9e15) {
      lua_pushinteger(L, static_cast<lua_Integer>(v));
    } else {
      lua_pushnumber(L, v);
    }
    lua_setfield(L, -2, keys[k].c_str());
  }
}

LuaEnv* test_env(lua_State* L, int idx) {
  return static_cast<LuaEnv*>(luaL_testudata(L, idx, kEnvMeta));
}

LuaEnv& check_env(lua_State* L, int idx) {
  return *static_cast<LuaEnv*>(luaL_checkudata(L, idx, kEnvMeta));
}

void register_policy_resolver(PolicyResolver resolver) {
  resolvers().push_back(std::move(resolver));
}

}  // namespace tp::lua

namespace tp::shell {

void open_env_module(lua_State* L) {
  using namespace tp::lua;
  open_array_module(L);
  if (luaL_newmetatable(L, kEnvMeta)) {
    TP_LUA_FIELD(L, "__index", e_index);
    TP_LUA_FIELD(L, "__tostring", e_tostring);
    TP_LUA_FIELD(L, "__gc", e_gc);
    TP_LUA_FIELD(L, "reset", e_reset);
    TP_LUA_FIELD(L, "step", e_step);
    TP_LUA_FIELD(L, "demonstrator", e_demonstrator);
    TP_LUA_FIELD(L, "observation", e_obs);
    TP_LUA_FIELD(L, "final_observation", e_final_obs);
    TP_LUA_FIELD(L, "episodes", e_episodes);
    TP_LUA_FIELD(L, "spaces", e_spaces);
    TP_LUA_FIELD(L, "config", e_config);
    TP_LUA_FIELD(L, "set_param", e_set_param);
    TP_LUA_FIELD(L, "get_param", e_get_param);
    TP_LUA_FIELD(L, "params", e_params);
    TP_LUA_FIELD(L, "get_state", e_get_state);
    TP_LUA_FIELD(L, "set_state", e_set_state);
    TP_LUA_FIELD(L, "save_state", e_save_state);
    TP_LUA_FIELD(L, "load_state", e_load_state);
  }
  lua_pop(L, 1);
  push_taskphase_table(L);
  TP_LUA_FIELD(L, "make", l_make);
  TP_LUA_FIELD(L, "evaluate", l_evaluate);
  TP_LUA_FIELD(L, "domains", l_domains);
  lua_pop(L, 1);
}

}  // namespace tp::shell
