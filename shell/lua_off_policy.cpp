// Lua bindings of the off-policy learners: taskphase.ddpg / td3 / her / sail / load_off_policy
// and the agent's methods.
#include <lua.hpp>

#include <memory>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "learners/demonstrations.h"
#include "learners/off_policy_agent.h"
#include "learners/sail.h"
#include "shell/lua_env.h"
#include "shell/lua_iteration.h"
#include "shell/lua_modules.h"
#include "shell/lua_util.h"

namespace tp::lua {
namespace {

constexpr const char* kOffPolicyMeta = "taskphase.OffPolicyAgent";

// `agent` is the agent the methods and evaluation use; for SAIL it is `sail`'s own agent (sharing
// its ownership), and the checkpoint is `sail`'s.
struct LuaOffPolicy {
  std::shared_ptr<OffPolicyAgent> agent;
  std::string algo;
  std::shared_ptr<SailAgent> sail;
};

LuaOffPolicy& check_off_policy(lua_State* L, int idx) {
  return *static_cast<LuaOffPolicy*>(luaL_checkudata(L, idx, kOffPolicyMeta));
}

// The env is kept alive by the agent userdata's user value.
void push_off_policy(lua_State* L, std::shared_ptr<OffPolicyAgent> agent, std::string algo,
                     int env_idx, std::shared_ptr<SailAgent> sail = nullptr) {
  env_idx = lua_absindex(L, env_idx);
  void* mem = lua_newuserdatauv(L, sizeof(LuaOffPolicy), 1);
  new (mem) LuaOffPolicy{std::move(agent), std::move(algo), std::move(sail)};
  luaL_setmetatable(L, kOffPolicyMeta);
  lua_pushvalue(L, env_idx);
  lua_setiuservalue(L, -2, 1);
}

std::string algo_of(const OffPolicyDef& d) {
  if (d.demo_episodes > 0 || d.relabel_k > 0) return "her";
  return d.ddpg.twin ? "td3" : "ddpg";
}

int make_agent(lua_State* L, const char* algo) {
  LuaEnv& e = check_env(L, 1);
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  OffPolicyDef d = off_policy_defaults(algo);
  // demo_file=PATH: the demonstration buffer from a file, all its trajectories unless
  // demo_episodes says how many of the first.
  const std::string file = c.text("demo_file", "");
  Demonstrations demos;
  if (!file.empty()) {
    demos = read_demonstrations(file);
    if (!c.has("demo_episodes")) d.demo_episodes = demos.trajectories();
  }
  read_off_policy_def(c, d);
  c.reject_unknown(std::string("taskphase.") + algo);
  auto agent = std::make_shared<OffPolicyAgent>(d, *e.env);
  if (!file.empty()) agent->use_demonstrations(demos, file);
  push_off_policy(L, std::move(agent), algo, 1);
  return 1;
}

int l_ddpg(lua_State* L) {
  return make_agent(L, "ddpg");
}
int l_td3(lua_State* L) {
  return make_agent(L, "td3");
}
int l_her(lua_State* L) {
  return make_agent(L, "her");
}

void push_sail(lua_State* L, std::shared_ptr<SailAgent> sail, int env_idx) {
  std::shared_ptr<OffPolicyAgent> agent(sail, &sail->agent());
  push_off_policy(L, std::move(agent), "sail", env_idx, std::move(sail));
}

int l_sail(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  OffPolicyDef d = sail_off_policy_defaults();
  SailDef s;
  if (c.has("demo_file"))
    throw ConfigError(
        "taskphase.sail: demo_file is not read (SAIL's teacher plays the domain's script)");
  read_sail_def(c, d, s);
  c.reject_unknown("taskphase.sail");
  push_sail(L, std::make_shared<SailAgent>(d, s, *e.env), 1);
  return 1;
}

// ---- agent:iterate{steps=} ----
int a_iterate(lua_State* L) {
  LuaOffPolicy& a = check_off_policy(L, 1);
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  const int64_t steps = c.integer("steps", 0, 0, int64_t(1) << 40);
  c.reject_unknown("agent:iterate (" + a.algo + ")");
  const OffPolicyStats st = a.agent->iterate(steps);
  push_iteration_result(L, a.agent->env_spec(), st);
  return 1;
}

int a_checkpoint(lua_State* L) {
  LuaOffPolicy& a = check_off_policy(L, 1);
  const auto bytes = a.sail ? a.sail->checkpoint() : a.agent->checkpoint();
  lua_pushlstring(L, reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return 1;
}

int a_info(lua_State* L) {
  LuaOffPolicy& a = check_off_policy(L, 1);
  const OffPolicyDef& d = a.agent->def();
  lua_newtable(L);
  lua_pushstring(L, a.algo.c_str());
  lua_setfield(L, -2, "algorithm");
  Config c;
  config_fields(d.ddpg, c);
  config_fields(d, c);
  if (a.sail) config_fields(a.sail->sail().def(), c);
  for (const auto& [k, v] : c.values()) {
    if (const double* x = std::get_if<double>(&v)) {
      lua_pushnumber(L, *x);
    } else if (const bool* b = std::get_if<bool>(&v)) {
      lua_pushboolean(L, *b);
    } else if (const std::string* s = std::get_if<std::string>(&v)) {
      lua_pushstring(L, s->c_str());
    } else {
      continue;
    }
    lua_setfield(L, -2, k.c_str());
  }
  lua_createtable(L, static_cast<int>(d.ddpg.hidden.size()), 0);
  for (size_t k = 0; k < d.ddpg.hidden.size(); ++k) {
    lua_pushinteger(L, d.ddpg.hidden[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  lua_setfield(L, -2, "hidden");
  if (a.sail) {
    const std::vector<int>& h = a.sail->sail().def().disc_hidden;
    lua_createtable(L, static_cast<int>(h.size()), 0);
    for (size_t k = 0; k < h.size(); ++k) {
      lua_pushinteger(L, h[k]);
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "disc_hidden");
  }
  lua_pushinteger(L, a.agent->iteration());
  lua_setfield(L, -2, "iteration");
  lua_pushinteger(L, a.agent->total_env_steps());
  lua_setfield(L, -2, "total_env_steps");
  lua_pushinteger(L, a.agent->buffer().size());
  lua_setfield(L, -2, "buffer_size");
  return 1;
}

int a_tostring(lua_State* L) {
  LuaOffPolicy& a = check_off_policy(L, 1);
  std::string h;
  for (int x : a.agent->def().ddpg.hidden) h += (h.empty() ? "" : "x") + std::to_string(x);
  lua_pushfstring(L, "%s agent (%s, iteration %d, %d transitions stored)", a.algo.c_str(),
                  h.c_str(), static_cast<int>(a.agent->iteration()),
                  static_cast<int>(a.agent->buffer().size()));
  return 1;
}

int a_gc(lua_State* L) {
  static_cast<LuaOffPolicy*>(luaL_checkudata(L, 1, kOffPolicyMeta))->~LuaOffPolicy();
  return 0;
}

// ---- taskphase.load_off_policy(blob, env): DDPG, TD3, HER and SAIL checkpoints ----
int l_load(lua_State* L) {
  size_t n = 0;
  const char* s = luaL_checklstring(L, 1, &n);
  LuaEnv& e = check_env(L, 2);
  const std::vector<uint8_t> bytes(reinterpret_cast<const uint8_t*>(s),
                                   reinterpret_cast<const uint8_t*>(s) + n);
  std::shared_ptr<OffPolicyAgent> agent;
  try {
    if (looks_like_sail_checkpoint(bytes.data(), bytes.size())) {
      push_sail(L, SailAgent::load(bytes, *e.env), 2);
      return 1;
    }
    agent = OffPolicyAgent::load(bytes, *e.env);
  } catch (const std::exception& ex) {
    return luaL_error(L, "taskphase.load_off_policy: %s", ex.what());
  }
  const std::string algo = algo_of(agent->def());
  push_off_policy(L, std::move(agent), algo, 2);
  return 1;
}

}  // namespace
}  // namespace tp::lua

namespace tp::shell {

void open_off_policy_module(lua_State* L) {
  using namespace tp::lua;
  if (luaL_newmetatable(L, kOffPolicyMeta)) {
    lua_newtable(L);
    TP_LUA_FIELD(L, "iterate", a_iterate);
    TP_LUA_FIELD(L, "checkpoint", a_checkpoint);
    TP_LUA_FIELD(L, "info", a_info);
    lua_setfield(L, -2, "__index");
    TP_LUA_FIELD(L, "__tostring", a_tostring);
    TP_LUA_FIELD(L, "__gc", a_gc);
  }
  lua_pop(L, 1);
  push_taskphase_table(L);
  TP_LUA_FIELD(L, "ddpg", l_ddpg);
  TP_LUA_FIELD(L, "td3", l_td3);
  TP_LUA_FIELD(L, "her", l_her);
  TP_LUA_FIELD(L, "sail", l_sail);
  TP_LUA_FIELD(L, "load_off_policy", l_load);
  lua_pop(L, 1);
  // taskphase.evaluate{policy = off-policy agent}: its deterministic actor, on the evaluation
  // env's instances (same observation and action sizes).
  register_policy_resolver([](lua_State* L, int idx, VecEnv& env) -> std::shared_ptr<BatchPolicy> {
    auto* a = static_cast<LuaOffPolicy*>(luaL_testudata(L, idx, kOffPolicyMeta));
    if (!a) return nullptr;
    if (a->agent->obs_dim() != env.obs_dim() || a->agent->act_dim() != env.act_dim())
      luaL_error(L, "taskphase.evaluate: the agent's sizes differ from the domain's");
    return a->agent;
  });
}

}  // namespace tp::shell
