// taskphase.airl / taskphase.load_airl and the airl object's methods: reward phasing from Lua.
#include "shell/lua_airl.h"

#include <algorithm>
#include <new>
#include <string>
#include <type_traits>
#include <vector>

#include "core/bytes.h"
#include "core/rng.h"
#include "engine/registry.h"
#include "learners/airl.h"
#include "learners/airl_state.h"
#include "learners/demonstrations.h"
#include "learners/expert_buffer.h"
#include "shell/lua_array.h"
#include "shell/lua_env.h"
#include "shell/lua_modules.h"
#include "shell/lua_mpi.h"
#include "shell/lua_util.h"

namespace tp::lua {
namespace {

constexpr const char* kAirlMeta = "taskphase.Airl";
// The demonstrations come from a second batch of the env's domain, made with the same options,
// or from a file that must fit the env.
struct DemoEnv {
  std::string name;
  Config options;  // the env's domain options without n, seed, threads
  int threads = 1;
  int obs_dim = 0, act_dim = 0;
};

struct LuaAirl {
  std::shared_ptr<Communicator> comm;  // data-parallel (declared first: it outlives the learner)
  std::shared_ptr<Airl> airl;
  DemoSource demo;
  DemoEnv env;
};

LuaAirl& check_airl(lua_State* L, int idx) {
  return *static_cast<LuaAirl*>(luaL_checkudata(L, idx, kAirlMeta));
}

DemoEnv demo_env(const LuaEnv& e) {
  DemoEnv d{e.name, {}, e.env->threads(), e.env->obs_dim(), e.env->act_dim()};
  for (const auto& [k, v] : e.config.values())
    if (k != "n" && k != "seed" && k != "threads") d.options.set(k, v);
  return d;
}

// The discriminator runs two fixed lanes: on two threads when the env has them (same results).
int disc_threads(const LuaEnv& e) {
  return std::min(e.env->threads(), 2);
}

std::shared_ptr<const ExpertBuffer> collect_demos(const DemoEnv& e, const DemoSource& d) {
  if (!d.file.empty()) {
    const Demonstrations demos = read_demonstrations(d.file);
    check_demonstrations_fit(demos, d.file, e.name, e.obs_dim, e.act_dim, 0, false);
    return std::make_shared<const ExpertBuffer>(ExpertBuffer::from_demonstrations(demos));
  }
  auto env = std::make_unique<VecEnv>(make_domain(e.name, d.envs, e.options), d.seed, e.threads);
  return std::make_shared<const ExpertBuffer>(ExpertBuffer::collect(*env, d.transitions));
}

void push_airl(lua_State* L, std::shared_ptr<Airl> airl, const DemoSource& d, DemoEnv env,
               std::shared_ptr<Communicator> comm) {
  if (comm) airl->set_communicator(comm.get());
  void* mem = lua_newuserdatauv(L, sizeof(LuaAirl), 0);
  new (mem) LuaAirl{std::move(comm), std::move(airl), d, std::move(env)};
  luaL_setmetatable(L, kAirlMeta);
}

AirlState parse_state(lua_State* L, int idx) {
  size_t len = 0;
  const char* s = luaL_checklstring(L, idx, &len);
  return read_airl_state(s, len);
}

// ---- taskphase.airl(env, {demos=, demo_transitions=, demo_envs=, demo_seed=, <AIRL options>}
//      [, taskphase.mpi.world]) or with demo_file=PATH (a .npz of `taskphase demos`' layout)
//      instead of the four collection options ----
int l_airl(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  Config cfg = config_from_table(L, 2);
  auto comm = optional_communicator(L, 3, "taskphase.airl");
  VecEnv& env = *e.env;
  DemoSource d;
  const AirlDef def = read_airl_def(cfg, env.obs_dim(), env.act_dim(), env.size());
  d.file = cfg.text("demo_file", "");
  if (!d.file.empty()) {
    for (const char* k : {"demos", "demo_transitions", "demo_envs", "demo_seed"})
      if (cfg.has(k))
        throw ConfigError(std::string("taskphase.airl: '") + k +
                          "' collects demonstrations; demo_file gives them instead (use one)");
    cfg.reject_unknown("taskphase.airl");
    auto expert = collect_demos(demo_env(e), d);
    d.demos = static_cast<int>(expert->episodes().size());
    d.envs = 1;
    d.transitions = expert->size();
    d.seed = 0;
    push_airl(L, std::make_shared<Airl>(def, std::move(expert), disc_threads(e)), d, demo_env(e),
              std::move(comm));
    return 1;
  }
  // demos counts episodes; demo_transitions (default demos x T) overrides the size directly.
  const int T = std::max(env.spec().max_episode_steps, 1);
  d.demos = static_cast<int>(cfg.integer("demos", ExpertBuffer::default_demos(T), 1, 1 << 24));
  d.transitions = cfg.integer("demo_transitions", int64_t(d.demos) * T, 1, int64_t(1) << 34);
  d.envs = static_cast<int>(cfg.integer("demo_envs", std::min(d.demos, 64), 1, 1 << 16));
  d.seed = static_cast<uint64_t>(
      cfg.integer("demo_seed", static_cast<int64_t>(derive_seed(def.seed, 0x44454D4F) >> 12), 0,
                  int64_t(1) << 53));
  cfg.reject_unknown("taskphase.airl");
  auto airl = std::make_shared<Airl>(def, collect_demos(demo_env(e), d), disc_threads(e));
  push_airl(L, std::move(airl), d, demo_env(e), std::move(comm));
  return 1;
}

// Checks a saved state against the env it is to be used with.
void check_fits(const AirlState& saved, const LuaEnv& e) {
  if (saved.env_name != e.name)
    throw std::runtime_error("AIRL state was made on '" + saved.env_name + "', the env is '" +
                             e.name + "'");
  const AirlDef def = Airl::peek_def(saved.inner);
  if (def.obs_dim != e.env->obs_dim() || def.act_dim != e.env->act_dim() ||
      def.n_envs != e.env->size())
    throw std::runtime_error("AIRL state is for obs/act " + std::to_string(def.obs_dim) + "/" +
                             std::to_string(def.act_dim) + " with n=" + std::to_string(def.n_envs) +
                             ", the env has " + std::to_string(e.env->obs_dim()) + "/" +
                             std::to_string(e.env->act_dim()) +
                             " with n=" + std::to_string(e.env->size()));
}

// ---- taskphase.load_airl(bytes, env[, taskphase.mpi.world]) ----
int l_load_airl(lua_State* L) {
  const AirlState saved = parse_state(L, 1);
  LuaEnv& e = check_env(L, 2);
  auto comm = optional_communicator(L, 3, "taskphase.load_airl");
  check_fits(saved, e);
  std::shared_ptr<Airl> airl =
      Airl::load(saved.inner, collect_demos(demo_env(e), saved.demo), disc_threads(e));
  push_airl(L, std::move(airl), saved.demo, demo_env(e), std::move(comm));
  return 1;
}

// ---- airl:load(bytes): continue from a saved state (a checkpoint's) in place ----
// The demonstrations are reused when the state was made from the same ones, else re-collected
// from the saved seed and size; either way they must match the state's fingerprint.
int a_load(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  const AirlState saved = parse_state(L, 2);
  if (saved.env_name != a.env.name)
    throw std::runtime_error("AIRL state was made on '" + saved.env_name + "', this one on '" +
                             a.env.name + "'");
  // Sizes first: re-collecting demonstrations for a state that cannot fit is wasted minutes.
  const AirlDef def = Airl::peek_def(saved.inner);
  if (def.n_envs != a.airl->def().n_envs || def.obs_dim != a.airl->def().obs_dim ||
      def.act_dim != a.airl->def().act_dim)
    throw std::runtime_error("AIRL state is for another batch size or observation size");
  auto expert = saved.demo == a.demo ? a.airl->expert_ptr() : collect_demos(a.env, saved.demo);
  std::shared_ptr<Airl> loaded =
      Airl::load(saved.inner, std::move(expert), std::min(a.env.threads, 2));
  if (a.comm) loaded->set_communicator(a.comm.get());
  a.airl = std::move(loaded);
  a.demo = saved.demo;
  return 0;
}

// airl:checksum(): the discriminator's parameters summed in double (ranks must agree on it).
int a_checksum(lua_State* L) {
  double sum = 0.0;
  for (float p : check_airl(L, 1).airl->discriminator().params()) sum += p;
  lua_pushnumber(L, sum);
  return 1;
}

void set_number(lua_State* L, const char* k, double v) {
  lua_pushnumber(L, v);
  lua_setfield(L, -2, k);
}

void set_integer(lua_State* L, const char* k, int64_t v) {
  lua_pushinteger(L, static_cast<lua_Integer>(v));
  lua_setfield(L, -2, k);
}

// airl:stats(): the last process() call's numbers (what the experiment scripts log).
int a_stats(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  const AirlStats& s = a.airl->stats();
  lua_createtable(L, 0, 20);
  for_each_field(s, [&](const char* name, auto v, unsigned flags) {
    if ((flags & kAirlIfSet) && v < 0) return;
    if constexpr (std::is_integral_v<decltype(v)>) {
      set_integer(L, name, v);
    } else {
      set_number(L, name, v);
    }
  });
  set_number(L, "dense_scale", a.airl->def().dense_scale);
  set_number(L, "disc_lr", a.airl->def().lr);
  set_integer(L, "demo_transitions", a.airl->expert().size());
  set_number(L, "demo_return", a.airl->expert().mean_episode_return());
  set_integer(L, "demo_episodes", static_cast<int64_t>(a.airl->expert().episodes().size()));
  return 1;
}

// airl:config(): every option in effect, for the results store.
int a_config(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  const AirlDef& d = a.airl->def();
  Config all, c;
  config_fields(d, all);
  // precision only when not fp32, so the configs of runs before it existed read as they did.
  for (const auto& [k, v] : all.values())
    if (k != "precision" || d.precision != Precision::fp32) c.set(k, v);
  c.set("demos", double(a.demo.demos));
  c.set("demo_transitions", double(a.demo.transitions));
  c.set("demo_envs", double(a.demo.envs));
  c.set("demo_seed", double(a.demo.seed));
  if (!a.demo.file.empty()) c.set("demo_file", a.demo.file);
  c.set("state_only", true);
  push_config(L, c);
  return 1;
}

// Rows in the value at idx: an Array's first dimension, or the length of a table (of rows, or
// flat with `cols` numbers per row).
int row_count(lua_State* L, int idx, int cols, const char* what) {
  if (Array* arr = test_array(L, idx)) {
    if (arr->shape.size() >= 2) return arr->shape[0];
    return static_cast<int>(arr->size() / size_t(cols));
  }
  if (!lua_istable(L, idx)) luaL_error(L, "airl:reward: %s must be an array or a table", what);
  const int n = static_cast<int>(lua_rawlen(L, idx));
  lua_rawgeti(L, idx, 1);
  const bool nested = lua_istable(L, -1) || test_array(L, -1) != nullptr;
  lua_pop(L, 1);
  return nested ? n : n / std::max(cols, 1);
}

// airl:reward(obs, act, next_obs, logp [, terminated]) -> R_d [n], f [n]
int a_reward(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  const int od = a.airl->def().obs_dim, ad = a.airl->def().act_dim;
  const int n = row_count(L, 2, od, "obs");
  if (n < 1) return luaL_error(L, "airl:reward: no transitions given");
  std::vector<float> obs(size_t(n) * od), act(size_t(n) * ad), next(size_t(n) * od), logp(n);
  read_matrix(L, 2, n, od, obs.data(), "airl:reward obs");
  read_matrix(L, 3, n, ad, act.data(), "airl:reward act");  // checked; g is state-only
  read_matrix(L, 4, n, od, next.data(), "airl:reward next_obs");
  read_matrix(L, 5, n, 1, logp.data(), "airl:reward logp");
  std::vector<uint8_t> done(n, 0);
  if (!lua_isnoneornil(L, 6)) {
    std::vector<float> d(n);
    read_matrix(L, 6, n, 1, d.data(), "airl:reward terminated");
    for (int i = 0; i < n; ++i) done[i] = d[i] != 0.0f;
  }
  Array& r = push_array(L, {n});
  Array& f = push_array(L, {n});
  a.airl->reward(obs.data(), next.data(), done.data(), logp.data(), n, r.ptr(), f.ptr());
  return 2;
}

int a_save(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  const auto b = write_airl_state({a.env.name, a.demo, a.airl->save()});
  lua_pushlstring(L, reinterpret_cast<const char*>(b.data()), b.size());
  return 1;
}

// airl:set{lr = x}: the late-stage discriminator learning rate of the phasing schedule.
int a_set(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  Config c = config_from_table(L, 2);
  a.airl->set(c);
  c.reject_unknown("airl:set");
  return 0;
}

int a_tostring(lua_State* L) {
  LuaAirl& a = check_airl(L, 1);
  const AirlDef& d = a.airl->def();
  lua_pushfstring(L, "Airl(%s, obs=%d, demos=%d transitions, form=%s, scale=%f, mixer=%s)",
                  a.env.name.c_str(), d.obs_dim, static_cast<int>(a.airl->expert().size()),
                  enum_name(d.dense_form), d.dense_scale, enum_name(d.mixer));
  return 1;
}

int a_gc(lua_State* L) {
  check_airl(L, 1).~LuaAirl();
  return 0;
}

}  // namespace

std::shared_ptr<RewardHook> test_reward_hook(lua_State* L, int idx) {
  auto* a = static_cast<LuaAirl*>(luaL_testudata(L, idx, kAirlMeta));
  return a ? a->airl : nullptr;
}

}  // namespace tp::lua

namespace tp::shell {

void open_airl_module(lua_State* L) {
  using namespace tp::lua;
  if (luaL_newmetatable(L, kAirlMeta)) {
    lua_pushvalue(L, -1);
    lua_setfield(L, -2, "__index");
    TP_LUA_FIELD(L, "__tostring", a_tostring);
    TP_LUA_FIELD(L, "__gc", a_gc);
    TP_LUA_FIELD(L, "stats", a_stats);
    TP_LUA_FIELD(L, "config", a_config);
    TP_LUA_FIELD(L, "reward", a_reward);
    TP_LUA_FIELD(L, "save", a_save);
    TP_LUA_FIELD(L, "set", a_set);
    TP_LUA_FIELD(L, "load", a_load);
    TP_LUA_FIELD(L, "checksum", a_checksum);
  }
  lua_pop(L, 1);
  push_taskphase_table(L);
  TP_LUA_FIELD(L, "airl", l_airl);
  TP_LUA_FIELD(L, "load_airl", l_load_airl);
  lua_pop(L, 1);
}

}  // namespace tp::shell
