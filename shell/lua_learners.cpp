// Lua bindings of the learners: taskphase.ppo / taskphase.load and the agent's methods.
#include <lua.hpp>

#include <cstring>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "learners/agent.h"
#include "learners/airl.h"
#include "learners/demonstrations.h"
#include "shell/lua_airl.h"
#include "shell/lua_array.h"
#include "shell/lua_env.h"
#include "shell/lua_iteration.h"
#include "shell/lua_modules.h"
#include "shell/lua_mpi.h"
#include "shell/lua_util.h"
#include "shell/trained_policy.h"

namespace tp::lua {
namespace {

constexpr const char* kAgentMeta = "taskphase.Agent";

// The env the agent trains on is kept alive by the agent userdata's user value; the
// communicator of a data-parallel agent by `comm` (declared first: it outlives the agent).
struct LuaAgent {
  std::shared_ptr<Communicator> comm;
  std::shared_ptr<Agent> agent;
};

Agent& check_agent(lua_State* L, int idx) {
  return *static_cast<LuaAgent*>(luaL_checkudata(L, idx, kAgentMeta))->agent;
}

void push_agent(lua_State* L, std::shared_ptr<Agent> agent, int env_idx,
                std::shared_ptr<Communicator> comm = nullptr) {
  env_idx = lua_absindex(L, env_idx);
  void* mem = lua_newuserdatauv(L, sizeof(LuaAgent), 1);
  new (mem) LuaAgent{std::move(comm), std::move(agent)};
  luaL_setmetatable(L, kAgentMeta);
  lua_pushvalue(L, env_idx);
  lua_setiuservalue(L, -2, 1);
}

// ---- taskphase.ppo(env, {hidden=, lr=, ..., rnd = {...} or true}[, taskphase.mpi.world]) ----
int l_ppo(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  auto comm = optional_communicator(L, 3, "taskphase.ppo");
  VecEnv& env = *e.env;
  PpoDef d = read_ppo_def(c, env.obs_dim(), env.act_dim());
  c.reject_unknown("taskphase.ppo");
  push_agent(L, std::make_shared<Agent>(d, env, comm.get()), 1, comm);
  return 1;
}

void set_number(lua_State* L, const char* k, double v) {
  lua_pushnumber(L, v);
  lua_setfield(L, -2, k);
}

// Sets t[name] = value on the table at the top, integers as Lua integers.
// The options of agent:iterate without `reward` (an object, not a plain option), and that hook.
Config iterate_options(lua_State* L, int idx, std::shared_ptr<RewardHook>& hook) {
  if (lua_isnoneornil(L, idx)) return Config{};
  luaL_checktype(L, idx, LUA_TTABLE);
  lua_newtable(L);  // a copy without `reward`, so the caller's table is left alone
  lua_pushnil(L);
  while (lua_next(L, idx) != 0) {
    if (lua_type(L, -2) == LUA_TSTRING && std::strcmp(lua_tostring(L, -2), "reward") == 0) {
      hook = test_reward_hook(L, -1);
      if (!hook) luaL_error(L, "agent:iterate: 'reward' must be an object made by taskphase.airl");
      lua_pop(L, 1);
      continue;
    }
    lua_pushvalue(L, -2);
    lua_insert(L, -2);
    lua_settable(L, -4);
  }
  Config c = config_from_table(L, -1);
  lua_pop(L, 1);
  return c;
}

// ---- agent:iterate{steps=, beta=, mixer=, reward=, reward_beta=, ...} ----
int a_iterate(lua_State* L) {
  Agent& a = check_agent(L, 1);
  std::shared_ptr<RewardHook> hook;
  Config c = iterate_options(L, 2, hook);
  IterateDef d = a.read_iterate_def(c, hook != nullptr);
  c.reject_unknown("agent:iterate");
  d.reward = std::move(hook);
  const IterationStats st = a.iterate(d);

  push_iteration_result(L, a.env().spec(), st);
  const auto& log_std = st.update.log_std;
  lua_createtable(L, static_cast<int>(log_std.size()), 0);
  for (size_t j = 0; j < log_std.size(); ++j) {
    lua_pushnumber(L, log_std[j]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(j + 1));
  }
  lua_setfield(L, -2, "log_std");
  return 1;
}

// ---- agent:bc{steps=, epochs=, loss=, lr=, ...}: clone the env's scripted demonstrator ----
int a_bc(lua_State* L) {
  Agent& a = check_agent(L, 1);
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  const BcWarmStartDef d = a.read_bc_def(c);
  c.reject_unknown("agent:bc");
  const BcWarmStartStats st = a.behaviour_clone(d);
  lua_newtable(L);
  for_each_field(st.bc, SetField{L});
  SetField{L}("demo_episodes", st.demo_episodes);
  return 1;
}

// ---- agent:set{lr=, ent_coef=, clip=, guide_coef=} ----
int a_set(lua_State* L) {
  Ppo& ppo = check_agent(L, 1).ppo();
  Config c = config_from_table(L, 2);
  ppo.set(c);
  c.reject_unknown("agent:set");
  return 0;
}

// ---- agent:init_from(checkpoint bytes): start from another agent's network (a fine-tune) ----
int a_init_from(lua_State* L) {
  Agent& a = check_agent(L, 1);
  size_t n = 0;
  const char* s = luaL_checklstring(L, 2, &n);
  a.init_from(std::vector<uint8_t>(s, s + n));
  return 0;
}

// ---- agent:act(obs [, {deterministic = true}]) -> actions [n x act], values [n] ----
int a_act(lua_State* L) {
  ActorCritic& pi = check_agent(L, 1).policy();
  const int od = pi.obs_dim(), ad = pi.act_dim();
  // Rows: a 2-D array's first dimension, a table of row tables' length, else one flat row.
  int n = 1;
  if (Array* arr = test_array(L, 2)) {
    if (arr->shape.size() == 2) n = arr->shape[0];
  } else if (lua_istable(L, 2)) {
    if (lua_rawgeti(L, 2, 1) == LUA_TTABLE) n = static_cast<int>(lua_rawlen(L, 2));
    lua_pop(L, 1);
  } else {
    return luaL_error(L, "agent:act: observations must be an array or a table of numbers");
  }
  lua_settop(L, 3);
  Config c = lua_isnil(L, 3) ? Config{} : config_from_table(L, 3);
  const bool deterministic = c.flag("deterministic", true);
  const int64_t seed = c.integer("seed", 1, 0, int64_t(1) << 53);
  c.reject_unknown("agent:act");
  std::vector<float> obs(size_t(n) * od), act(size_t(n) * ad), noise(act.size(), 0.0f), logp(n),
      v(n);
  read_matrix(L, 2, n, od, obs.data(), "agent:act observations");
  if (!deterministic) {
    Rng rng(static_cast<uint64_t>(seed));
    for (auto& x : noise) x = static_cast<float>(rng.normal());
  }
  pi.act(obs.data(), n, noise.data(), deterministic, act.data(), logp.data(), v.data());
  push_array(L, {n, ad}, act.data());
  push_array(L, {n}, v.data());
  return 2;
}

int a_save(lua_State* L) {
  const Agent& a = check_agent(L, 1);
  const std::string path = luaL_checkstring(L, 2);
  try {
    a.save_file(path);
  } catch (const std::exception& e) {
    return luaL_error(L, "agent:save: %s", e.what());
  }
  return 0;
}

int a_checkpoint(lua_State* L) {
  const auto bytes = check_agent(L, 1).checkpoint();
  lua_pushlstring(L, reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return 1;
}

int a_checksum(lua_State* L) {
  lua_pushnumber(L, check_agent(L, 1).policy().checksum());
  return 1;
}

// A definition's field as Lua sees it: integers as integers, enums by name.
void push_field(lua_State* L, double v) {
  lua_pushnumber(L, v);
}
void push_field(lua_State* L, int v) {
  lua_pushinteger(L, v);
}
void push_field(lua_State* L, uint64_t v) {
  lua_pushinteger(L, static_cast<lua_Integer>(v));
}
void push_field(lua_State* L, bool v) {
  lua_pushboolean(L, v);
}
void push_field(lua_State* L, const std::vector<int>& v) {
  lua_createtable(L, static_cast<int>(v.size()), 0);
  for (size_t k = 0; k < v.size(); ++k) {
    lua_pushinteger(L, v[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
}
template <NamedEnum E>
void push_field(lua_State* L, E v) {
  lua_pushstring(L, enum_name(v));
}

int a_info(lua_State* L) {
  Agent& a = check_agent(L, 1);
  const PpoDef& d = a.ppo().def();
  lua_newtable(L);
  // A summary rather than every option: the keys scripts and the golden outputs read, taken
  // from the field lists under their config keys, plus the network's two read by hand.
  static const std::set<std::string_view> kSummary = {
      "activation",    "gamma",       "lam",    "lr",        "clip",       "ent_coef",  "vf_coef",
      "max_grad_norm", "logz_weight", "epochs", "minibatch", "value_loss", "demo_term", "is_norm"};
  auto put = [&](const char*, const char* key, const auto& v, auto, auto) {
    if (!key || !kSummary.count(key)) return;
    push_field(L, v);
    lua_setfield(L, -2, key);
  };
  visit_fields(d.net, put);
  visit_fields(d.loss, put);
  visit_fields(d, put);
  push_field(L, d.net.hidden);
  lua_setfield(L, -2, "hidden");
  lua_pushstring(L, d.net.shared ? "shared" : "separate");
  lua_setfield(L, -2, "topology");
  if (d.rnd.on) {  // only then, so the summaries of runs without RND stay as they were
    lua_pushboolean(L, true);
    lua_setfield(L, -2, "rnd");
  }
  set_number(L, "beta", a.beta());
  lua_pushinteger(L, static_cast<lua_Integer>(a.policy().params().size()));
  lua_setfield(L, -2, "params");
  lua_pushinteger(L, a.ppo().iteration());
  lua_setfield(L, -2, "iteration");
  lua_pushinteger(L, a.total_env_steps());
  lua_setfield(L, -2, "total_env_steps");
  return 1;
}

int a_tostring(lua_State* L) {
  Agent& a = check_agent(L, 1);
  const PpoDef& d = a.ppo().def();
  std::string h;
  for (int x : d.net.hidden) h += (h.empty() ? "" : "x") + std::to_string(x);
  lua_pushfstring(L, "ppo agent (%s %s%s, %d params, iteration %d)", h.c_str(),
                  d.net.shared ? "shared" : "separate", d.rnd.on ? ", rnd" : "",
                  static_cast<int>(a.policy().params().size()),
                  static_cast<int>(a.ppo().iteration()));
  return 1;
}

int a_gc(lua_State* L) {
  static_cast<LuaAgent*>(luaL_checkudata(L, 1, kAgentMeta))->~LuaAgent();
  return 0;
}

// A checkpoint given as its bytes or as a file name.
std::vector<uint8_t> checkpoint_bytes(const char* s, size_t n) {
  if (looks_like_checkpoint(s, n))
    return std::vector<uint8_t>(reinterpret_cast<const uint8_t*>(s),
                                reinterpret_cast<const uint8_t*>(s) + n);
  return read_checkpoint_file(std::string(s, n));
}

// ---- taskphase.load(path_or_blob, env[, taskphase.mpi.world]) ----
int l_load(lua_State* L) {
  size_t n = 0;
  const char* s = luaL_checklstring(L, 1, &n);
  LuaEnv& e = check_env(L, 2);
  auto comm = optional_communicator(L, 3, "taskphase.load");
  push_agent(L, Agent::load(checkpoint_bytes(s, n), *e.env, comm.get()), 2, comm);
  return 1;
}

// ---- agent:share_learner(): rank 0's learner replaces the other ranks' (collective) ----
int a_share_learner(lua_State* L) {
  check_agent(L, 1).share_learner();
  return 0;
}

// ---- taskphase.demonstrations(path): a demonstrations file read and checked, summarised as
//      {domain=, obs_dim=, act_dim=, goal_dim=, trajectories=, steps=} ----
int l_demonstrations(lua_State* L) {
  const Demonstrations d = read_demonstrations(luaL_checkstring(L, 1));
  lua_createtable(L, 0, 6);
  lua_pushstring(L, d.domain.c_str());
  lua_setfield(L, -2, "domain");
  SetField{L}("obs_dim", d.obs_dim);
  SetField{L}("act_dim", d.act_dim);
  SetField{L}("goal_dim", d.goal_dim);
  SetField{L}("trajectories", d.trajectories());
  SetField{L}("steps", d.steps());
  return 1;
}

}  // namespace
}  // namespace tp::lua

namespace tp::shell {

void open_learners_module(lua_State* L) {
  using namespace tp::lua;
  if (luaL_newmetatable(L, kAgentMeta)) {
    lua_newtable(L);
    TP_LUA_FIELD(L, "iterate", a_iterate);
    TP_LUA_FIELD(L, "bc", a_bc);
    TP_LUA_FIELD(L, "set", a_set);
    TP_LUA_FIELD(L, "act", a_act);
    TP_LUA_FIELD(L, "save", a_save);
    TP_LUA_FIELD(L, "checkpoint", a_checkpoint);
    TP_LUA_FIELD(L, "share_learner", a_share_learner);
    TP_LUA_FIELD(L, "init_from", a_init_from);
    TP_LUA_FIELD(L, "checksum", a_checksum);
    TP_LUA_FIELD(L, "info", a_info);
    lua_setfield(L, -2, "__index");
    TP_LUA_FIELD(L, "__tostring", a_tostring);
    TP_LUA_FIELD(L, "__gc", a_gc);
  }
  lua_pop(L, 1);
  push_taskphase_table(L);
  TP_LUA_FIELD(L, "ppo", l_ppo);
  TP_LUA_FIELD(L, "load", l_load);
  TP_LUA_FIELD(L, "demonstrations", l_demonstrations);
  // taskphase.live_options.ppo / .airl: what agent:set and airl:set take, each key's {lo, hi} as
  // its field declares it (experiment.lua checks anneal.KEY against these).
  lua_newtable(L);
  const auto push_ranges = [&](const char* learner, const auto& keys, auto range_of) {
    lua_newtable(L);
    for (const char* key : keys) {
      const auto [lo, hi] = range_of(key);
      lua_createtable(L, 2, 0);
      lua_pushnumber(L, lo);
      lua_rawseti(L, -2, 1);
      lua_pushnumber(L, hi);
      lua_rawseti(L, -2, 2);
      lua_setfield(L, -2, key);
    }
    lua_setfield(L, -2, learner);
  };
  push_ranges("ppo", Ppo::kLiveOptions, [](const char* k) { return Ppo::live_option_range(k); });
  push_ranges("airl", Airl::kLiveOptions, [](const char* k) { return *field_range(AirlDef{}, k); });
  lua_setfield(L, -2, "live_options");
  lua_pop(L, 1);
  // taskphase.evaluate{policy = agent | checkpoint (bytes or path)}.
  register_policy_resolver([](lua_State* L, int idx, VecEnv& env) -> std::shared_ptr<BatchPolicy> {
    if (auto* a = static_cast<LuaAgent*>(luaL_testudata(L, idx, kAgentMeta))) {
      return std::shared_ptr<BatchPolicy>(a->agent, &a->agent->policy());
    }
    if (lua_type(L, idx) != LUA_TSTRING) return nullptr;
    size_t n = 0;
    const char* s = lua_tolstring(L, idx, &n);
    std::optional<std::vector<uint8_t>> bytes;
    if (looks_like_checkpoint(s, n)) {
      bytes = checkpoint_bytes(s, n);
    } else {
      bytes = tp::shell::trained_checkpoint(std::string(s, n));  // a file or DB:RUN
    }
    if (!bytes) return nullptr;
    return policy_from_checkpoint(*bytes, env.obs_dim(), env.act_dim(), &env.pool());
  });
}

}  // namespace tp::shell
