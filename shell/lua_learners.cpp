// Lua bindings of the learners: taskphase.ppo / taskphase.load and the agent's methods.
#include <lua.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/rollout.h"
#include "engine/core/bytes.h"
#include "learners/airl.h"
#include "learners/bc.h"
#include "learners/ppo.h"
#include "shell/lua_airl.h"
#include "shell/lua_array.h"
#include "shell/lua_env.h"
#include "shell/lua_modules.h"
#include "shell/lua_util.h"

namespace tp::lua {
namespace {

constexpr const char* kAgentMeta = "taskphase.Agent";

// Everything an agent needs between iterations. The env it trains on is kept alive by the
// agent userdata's user value.
struct AgentState {
  VecEnv* env = nullptr;
  std::unique_ptr<Ppo> ppo;
  std::unique_ptr<RolloutCollector> collector;
  std::unique_ptr<ControlMixer> mixer;
  ControlMixerDef mixer_def;
  uint64_t mixer_generation = 0;  // bumped whenever the variant changes (new streams)
  Rollout ro;
  int64_t total_env_steps = 0;
  double beta = 1.0;
};

struct LuaAgent {
  std::shared_ptr<AgentState> state;
};

LuaAgent& check_agent(lua_State* L, int idx) {
  return *static_cast<LuaAgent*>(luaL_checkudata(L, idx, kAgentMeta));
}

uint64_t mixer_seed(const AgentState& a) {
  return derive_seed(a.ppo->def().seed, 0x4D4958, a.mixer_generation);  // "MIX"
}

void write_mixer_def(ByteWriter& w, const ControlMixerDef& d) {
  w.put_string(d.variant);
  w.put<double>(d.beta);
  w.put<int32_t>(d.block);
  w.put_string(d.fixed_rule);
  w.put<double>(d.demo_random_prob);
  w.put<double>(d.demo_density);
  w.put<double>(d.random_density);
}

ControlMixerDef read_mixer_def(ByteReader& r) {
  ControlMixerDef d;
  d.variant = r.get_string();
  d.beta = r.get<double>();
  d.block = r.get<int32_t>();
  d.fixed_rule = r.get_string();
  d.demo_random_prob = r.get<double>();
  d.demo_density = r.get<double>();
  d.random_density = r.get<double>();
  return d;
}

std::vector<uint8_t> agent_checkpoint(const AgentState& a) {
  std::map<std::string, std::vector<uint8_t>> extras;
  extras["collector"] = a.collector->save_state();
  ByteWriter w;
  w.put<int64_t>(a.total_env_steps);
  w.put<double>(a.beta);
  w.put<uint64_t>(a.mixer_generation);
  w.put<uint8_t>(a.mixer != nullptr);
  write_mixer_def(w, a.mixer_def);
  if (a.mixer) w.put_vector(a.mixer->save_state());
  extras["agent"] = w.take();
  return a.ppo->save(extras);
}

// Builds an agent for `env` from a checkpoint blob; the env must have the same sizes.
std::shared_ptr<AgentState> agent_from_checkpoint(const std::vector<uint8_t>& bytes, VecEnv& env) {
  auto a = std::make_shared<AgentState>();
  a->env = &env;
  std::map<std::string, std::vector<uint8_t>> extras;
  a->ppo = Ppo::load(bytes, &env.pool(), &extras);
  if (a->ppo->policy().obs_dim() != env.obs_dim() || a->ppo->policy().act_dim() != env.act_dim())
    throw std::runtime_error("checkpoint is for obs " + std::to_string(a->ppo->policy().obs_dim()) +
                             " / act " + std::to_string(a->ppo->policy().act_dim()) +
                             ", the env has " + std::to_string(env.obs_dim()) + " / " +
                             std::to_string(env.act_dim()));
  if (a->ppo->n_envs() != env.size())
    throw std::runtime_error("checkpoint was trained with " + std::to_string(a->ppo->n_envs()) +
                             " instances, the env has " + std::to_string(env.size()));
  a->collector = std::make_unique<RolloutCollector>(env.size(), env.act_dim(), 0);
  if (extras.count("collector")) a->collector->load_state(extras["collector"]);
  if (extras.count("agent")) {
    ByteReader r(extras["agent"], "agent state");
    a->total_env_steps = r.get<int64_t>();
    a->beta = r.get<double>();
    a->mixer_generation = r.get<uint64_t>();
    const bool has_mixer = r.get<uint8_t>() != 0;
    a->mixer_def = read_mixer_def(r);
    if (has_mixer) {
      a->mixer =
          std::make_unique<ControlMixer>(env.spec(), env.size(), mixer_seed(*a), a->mixer_def);
      a->mixer->load_state(r.get_vector<uint8_t>());
    }
    r.expect_done();
  }
  return a;
}

void push_agent(lua_State* L, std::shared_ptr<AgentState> state, int env_idx) {
  env_idx = lua_absindex(L, env_idx);
  void* mem = lua_newuserdatauv(L, sizeof(LuaAgent), 1);
  new (mem) LuaAgent{std::move(state)};
  luaL_setmetatable(L, kAgentMeta);
  lua_pushvalue(L, env_idx);
  lua_setiuservalue(L, -2, 1);
}

// ---- taskphase.ppo(env, {hidden=, lr=, ...}) ----
int l_ppo(lua_State* L) {
  LuaEnv& e = check_env(L, 1);
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  VecEnv& env = *e.env;
  PpoDef d = read_ppo_def(c, env.obs_dim(), env.act_dim());
  c.reject_unknown("taskphase.ppo");
  auto a = std::make_shared<AgentState>();
  a->env = &env;
  a->ppo = std::make_unique<Ppo>(d, env.size(), &env.pool());
  a->collector =
      std::make_unique<RolloutCollector>(env.size(), env.act_dim(), derive_seed(d.seed, 0x434F4C));
  push_agent(L, std::move(a), 1);
  return 1;
}

void set_number(lua_State* L, const char* k, double v) {
  lua_pushnumber(L, v);
  lua_setfield(L, -2, k);
}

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
  AgentState& a = *check_agent(L, 1).state;
  VecEnv& env = *a.env;
  std::shared_ptr<RewardHook> hook;
  Config c = iterate_options(L, 2, hook);
  // Reward phasing: R = R_f + (1 - reward_beta) R_d; its own continuum, apart from control's beta.
  const double reward_beta = c.number("reward_beta", 1.0, 0.0, 1.0);
  if (hook && !c.has("reward_beta"))
    throw ConfigError(
        "agent:iterate: 'reward' needs 'reward_beta' in [0, 1] (the dense reward's "
        "weight is 1 - reward_beta)");
  const int N = env.size();
  const int64_t steps = c.integer("steps", int64_t(N) * 128, 1, int64_t(1) << 31);
  const double beta = c.number("beta", 1.0, 0.0, 1.0);
  ControlMixerDef md = a.mixer_def;
  md.variant = c.choice("mixer", md.variant, {"random_step", "random_block", "fixed_step"});
  md.block = static_cast<int>(c.integer("block", md.block, 1, 1 << 20));
  md.fixed_rule = c.choice("fixed_rule", md.fixed_rule, {"paper", "prefix"});
  md.demo_random_prob = c.number("demo_random_prob", md.demo_random_prob, -1.0, 1.0);
  md.demo_density = c.number("demo_density", md.demo_density, -1.0, 1e6);
  md.random_density = c.number("random_density", md.random_density, -1.0, 1e6);
  const bool deterministic = c.flag("deterministic", false);
  c.reject_unknown("agent:iterate");
  if (steps % N != 0)
    throw ConfigError("agent:iterate: steps = " + std::to_string(steps) +
                      " must be a multiple of the env's " + std::to_string(N) + " instances");
  const int T = static_cast<int>(steps / N);
  md.beta = beta;
  const bool same_kind = a.mixer && md.variant == a.mixer_def.variant &&
                         md.block == a.mixer_def.block && md.fixed_rule == a.mixer_def.fixed_rule &&
                         md.demo_random_prob == a.mixer_def.demo_random_prob &&
                         md.demo_density == a.mixer_def.demo_density &&
                         md.random_density == a.mixer_def.random_density;
  if (beta < 1.0 || a.mixer) {
    if (!same_kind) {
      ++a.mixer_generation;
      a.mixer = std::make_unique<ControlMixer>(env.spec(), N, mixer_seed(a), md);
    }
    a.mixer->set_beta(beta);
  }
  a.mixer_def = md;
  a.beta = beta;

  const auto t0 = std::chrono::steady_clock::now();
  a.collector->collect(env, a.ppo->policy(), beta < 1.0 ? a.mixer.get() : nullptr, T, a.ro,
                       deterministic);
  const double collect_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (hook) hook->process(a.ro, a.ppo->policy(), reward_beta);
  const PpoStats st = a.ppo->update(a.ro);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  a.total_env_steps += a.ro.env_steps;

  lua_newtable(L);
  const auto& keys = env.spec().episode_keys;
  std::vector<double> info(keys.size(), 0.0);
  double ret = 0;
  for (const auto& ep : a.ro.episodes) {
    ret += ep.ret;
    for (size_t k = 0; k < info.size() && k < ep.info.size(); ++k) info[k] += ep.info[k];
  }
  const size_t ne = a.ro.episodes.size();
  lua_pushinteger(L, static_cast<lua_Integer>(ne));
  lua_setfield(L, -2, "episodes");
  // Each finished episode as a table, for curriculum schedules and the results store.
  lua_createtable(L, static_cast<int>(ne), 0);
  for (size_t k = 0; k < ne; ++k) {
    push_episode(L, env.spec(), a.ro.episodes[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  lua_setfield(L, -2, "episode_list");
  {
    // Mean per-step target reward of the rollout (the arm schedule's test statistic).
    double s = 0;
    for (float r : a.ro.env_rewards) s += r;
    set_number(L, "mean_reward", a.ro.env_rewards.empty() ? 0.0 : s / a.ro.env_rewards.size());
  }
  if (ne > 0) {
    set_number(L, "mean_return", ret / ne);
    lua_newtable(L);
    for (size_t k = 0; k < keys.size(); ++k) set_number(L, keys[k].c_str(), info[k] / ne);
    lua_setfield(L, -2, "info");
    for (size_t k = 0; k < keys.size(); ++k)
      if (keys[k] == "score") set_number(L, "score", info[k] / ne);
  }
  set_number(L, "policy_loss", st.policy_loss);
  set_number(L, "value_loss", st.value_loss);
  set_number(L, "entropy", st.entropy);
  set_number(L, "total_loss", st.total_loss);
  set_number(L, "approx_kl", st.approx_kl);
  set_number(L, "clip_frac", st.clip_frac);
  set_number(L, "explained_variance", st.explained_variance);
  set_number(L, "grad_norm", st.grad_norm);
  set_number(L, "lr", st.lr);
  set_number(L, "ent_coef", st.ent_coef);
  set_number(L, "beta", beta);
  set_number(L, "demo_share", st.demo_share);
  set_number(L, "demo_rho_mean", st.demo_rho_mean);
  set_number(L, "demo_rho_max", st.demo_rho_max);
  set_number(L, "demo_clipped", st.demo_clipped);
  set_number(L, "demo_ess", st.demo_ess);
  set_number(L, "demo_logp", st.demo_logp);
  set_number(L, "demo_z", st.demo_z);
  set_number(L, "demo_loss_share", st.demo_loss_share);
  set_number(L, "reward_scale", st.reward_scale);
  if (const auto* airl = dynamic_cast<const Airl*>(hook.get())) {
    set_number(L, "reward_beta", reward_beta);
    set_number(L, "disc_loss", airl->stats().disc_loss);
    set_number(L, "disc_acc_expert", airl->stats().disc_acc_expert);
    set_number(L, "disc_acc_policy", airl->stats().disc_acc_policy);
    set_number(L, "dense_reward_mean", airl->stats().dense_reward_mean);
    set_number(L, "dense_raw_mean", airl->stats().dense_raw_mean);
    set_number(L, "logit_expert", airl->stats().logit_expert);
    set_number(L, "logit_policy", airl->stats().logit_policy);
    set_number(L, "disc_steps", airl->stats().disc_steps);
    set_number(L, "disc_skipped", airl->stats().disc_skipped);
    if (airl->def().grad_penalty > 0) set_number(L, "disc_gp", airl->stats().disc_gp);
    if (airl->stats().dense_auc >= 0) set_number(L, "dense_auc", airl->stats().dense_auc);
    if (airl->stats().f_auc >= 0) set_number(L, "f_auc", airl->stats().f_auc);
  }
  lua_pushinteger(L, st.ratio_limited);
  lua_setfield(L, -2, "ratio_limited");
  lua_pushinteger(L, st.epochs);
  lua_setfield(L, -2, "epochs");
  lua_pushinteger(L, st.minibatch_steps);
  lua_setfield(L, -2, "minibatch_steps");
  lua_pushinteger(L, a.ro.env_steps);
  lua_setfield(L, -2, "env_steps");
  lua_pushinteger(L, a.total_env_steps);
  lua_setfield(L, -2, "total_env_steps");
  lua_pushinteger(L, a.ppo->iteration());
  lua_setfield(L, -2, "iteration");
  set_number(L, "collect_seconds", collect_s);
  set_number(L, "update_seconds", st.seconds);
  set_number(L, "wall_seconds", wall);
  set_number(L, "samples_per_s", wall > 0 ? a.ro.env_steps / wall : 0.0);
  set_number(L, "collect_steps_per_s", collect_s > 0 ? a.ro.env_steps / collect_s : 0.0);
  set_number(L, "update_samples_per_s", st.samples_per_s);
  lua_createtable(L, static_cast<int>(st.log_std.size()), 0);
  for (size_t j = 0; j < st.log_std.size(); ++j) {
    lua_pushnumber(L, st.log_std[j]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(j + 1));
  }
  lua_setfield(L, -2, "log_std");
  return 1;
}

// ---- agent:bc{steps=, epochs=, loss=, lr=, ...}: clone the env's scripted demonstrator ----
int a_bc(lua_State* L) {
  AgentState& a = *check_agent(L, 1).state;
  VecEnv& env = *a.env;
  Config c = lua_isnoneornil(L, 2) ? Config{} : config_from_table(L, 2);
  const int N = env.size();
  const int64_t steps = c.integer("steps", int64_t(N) * 256, 1, int64_t(1) << 31);
  BcDef d = read_bc_def(c);
  c.reject_unknown("agent:bc");
  if (steps % N != 0)
    throw ConfigError("agent:bc: steps = " + std::to_string(steps) +
                      " must be a multiple of the env's " + std::to_string(N) + " instances");
  // Pure scripted demonstrator: beta = 0 and no random injection.
  ControlMixerDef md;
  md.beta = 0.0;
  md.demo_random_prob = 0.0;
  ControlMixer mixer(env.spec(), N, derive_seed(d.seed, 0x4243), md);
  Rollout ro;
  RolloutCollector col(N, env.act_dim(), derive_seed(d.seed, 0x424343));
  const int T = static_cast<int>(steps / N);
  col.collect(env, a.ppo->policy(), &mixer, T, ro);
  BcData data;
  data.obs_dim = env.obs_dim();
  data.act_dim = env.act_dim();
  data.obs = ro.obs;
  data.act = ro.actions;
  data.episode.resize(size_t(T) * N);
  std::vector<int64_t> ep(N, 0);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      const size_t k = size_t(t) * N + i;
      data.episode[k] = int64_t(i) * (int64_t(1) << 32) + ep[i];
      if (ro.terminated[k] || ro.truncated[k]) ++ep[i];
    }
  const BcStats st = behaviour_clone(a.ppo->policy(), data, d);
  a.total_env_steps += ro.env_steps;
  lua_newtable(L);
  set_number(L, "train_loss", st.train_loss);
  set_number(L, "val_loss", st.val_loss);
  set_number(L, "val_agreement", st.val_agreement);
  lua_pushinteger(L, st.epochs);
  lua_setfield(L, -2, "epochs");
  lua_pushinteger(L, st.best_epoch);
  lua_setfield(L, -2, "best_epoch");
  lua_pushinteger(L, st.train_rows);
  lua_setfield(L, -2, "train_rows");
  lua_pushinteger(L, st.val_rows);
  lua_setfield(L, -2, "val_rows");
  lua_pushinteger(L, static_cast<lua_Integer>(ro.episodes.size()));
  lua_setfield(L, -2, "demo_episodes");
  return 1;
}

// ---- agent:set{lr=, ent_coef=, clip=} ----
int a_set(lua_State* L) {
  AgentState& a = *check_agent(L, 1).state;
  Config c = config_from_table(L, 2);
  if (c.has("lr")) a.ppo->set_lr(c.number("lr", 0, 0.0, 1.0));
  if (c.has("ent_coef")) a.ppo->set_ent_coef(c.number("ent_coef", 0, -1.0, 10.0));
  if (c.has("clip")) a.ppo->set_clip(c.number("clip", 0.2, 1e-4, 10.0));
  c.reject_unknown("agent:set");
  return 0;
}

// ---- agent:act(obs [, {deterministic = true}]) -> actions [n x act], values [n] ----
int a_act(lua_State* L) {
  AgentState& a = *check_agent(L, 1).state;
  ActorCritic& pi = a.ppo->policy();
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
  AgentState& a = *check_agent(L, 1).state;
  const std::string path = luaL_checkstring(L, 2);
  const auto bytes = agent_checkpoint(a);
  const std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return luaL_error(L, "agent:save: cannot write '%s'", path.c_str());
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0)
    return luaL_error(L, "agent:save: writing '%s' failed", path.c_str());
  return 0;
}

int a_checkpoint(lua_State* L) {
  const auto bytes = agent_checkpoint(*check_agent(L, 1).state);
  lua_pushlstring(L, reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return 1;
}

int a_checksum(lua_State* L) {
  lua_pushnumber(L, check_agent(L, 1).state->ppo->policy().checksum());
  return 1;
}

int a_info(lua_State* L) {
  const AgentState& a = *check_agent(L, 1).state;
  const PpoDef& d = a.ppo->def();
  lua_newtable(L);
  lua_createtable(L, static_cast<int>(d.net.hidden.size()), 0);
  for (size_t k = 0; k < d.net.hidden.size(); ++k) {
    lua_pushinteger(L, d.net.hidden[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  lua_setfield(L, -2, "hidden");
  lua_pushstring(L, d.net.shared ? "shared" : "separate");
  lua_setfield(L, -2, "topology");
  lua_pushstring(L, activation_name(d.net.activation));
  lua_setfield(L, -2, "activation");
  for (auto [k, v] : {std::pair{"gamma", d.gamma},
                      {"lam", d.lam},
                      {"lr", d.lr},
                      {"clip", d.clip},
                      {"ent_coef", d.ent_coef},
                      {"vf_coef", d.vf_coef},
                      {"max_grad_norm", d.max_grad_norm},
                      {"logz_weight", d.logz_weight},
                      {"beta", a.beta}})
    set_number(L, k, v);
  lua_pushinteger(L, d.epochs);
  lua_setfield(L, -2, "epochs");
  lua_pushinteger(L, d.minibatch);
  lua_setfield(L, -2, "minibatch");
  lua_pushstring(L, value_loss_name(d.value_loss));
  lua_setfield(L, -2, "value_loss");
  lua_pushstring(L, demo_term_name(d.demo_term));
  lua_setfield(L, -2, "demo_term");
  lua_pushstring(L, is_norm_name(d.is_norm));
  lua_setfield(L, -2, "is_norm");
  lua_pushinteger(L, static_cast<lua_Integer>(a.ppo->policy().params().size()));
  lua_setfield(L, -2, "params");
  lua_pushinteger(L, a.ppo->iteration());
  lua_setfield(L, -2, "iteration");
  lua_pushinteger(L, a.total_env_steps);
  lua_setfield(L, -2, "total_env_steps");
  return 1;
}

int a_tostring(lua_State* L) {
  const AgentState& a = *check_agent(L, 1).state;
  const PpoDef& d = a.ppo->def();
  std::string h;
  for (int x : d.net.hidden) h += (h.empty() ? "" : "x") + std::to_string(x);
  lua_pushfstring(L, "ppo agent (%s %s, %d params, iteration %d)", h.c_str(),
                  d.net.shared ? "shared" : "separate",
                  static_cast<int>(a.ppo->policy().params().size()),
                  static_cast<int>(a.ppo->iteration()));
  return 1;
}

int a_gc(lua_State* L) {
  check_agent(L, 1).~LuaAgent();
  return 0;
}

bool looks_like_checkpoint(const char* s, size_t n) {
  uint32_t magic = 0;
  if (n < 8) return false;
  std::memcpy(&magic, s, 4);
  return magic == 0x4F505054;
}

// ---- taskphase.load(path_or_blob, env) ----
int l_load(lua_State* L) {
  size_t n = 0;
  const char* s = luaL_checklstring(L, 1, &n);
  LuaEnv& e = check_env(L, 2);
  std::vector<uint8_t> bytes;
  if (looks_like_checkpoint(s, n)) {
    bytes.assign(reinterpret_cast<const uint8_t*>(s), reinterpret_cast<const uint8_t*>(s) + n);
  } else {
    bytes = Ppo::read_file(std::string(s, n));
  }
  push_agent(L, agent_from_checkpoint(bytes, *e.env), 2);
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
  lua_pop(L, 1);
  // taskphase.evaluate{policy = agent | checkpoint path}.
  register_policy_resolver([](lua_State* L, int idx, VecEnv& env) -> std::shared_ptr<BatchPolicy> {
    if (auto* a = static_cast<LuaAgent*>(luaL_testudata(L, idx, kAgentMeta))) {
      ActorCritic& pi = a->state->ppo->policy();
      if (pi.obs_dim() != env.obs_dim() || pi.act_dim() != env.act_dim())
        throw std::runtime_error("the agent's policy does not fit this env's spaces");
      return std::shared_ptr<BatchPolicy>(a->state, &pi);
    }
    if (lua_type(L, idx) != LUA_TSTRING) return nullptr;
    size_t n = 0;
    const char* s = lua_tolstring(L, idx, &n);
    std::vector<uint8_t> bytes;
    if (looks_like_checkpoint(s, n)) {
      bytes.assign(reinterpret_cast<const uint8_t*>(s), reinterpret_cast<const uint8_t*>(s) + n);
    } else {
      FILE* f = std::fopen(std::string(s, n).c_str(), "rb");
      if (!f) return nullptr;
      std::fclose(f);
      bytes = Ppo::read_file(std::string(s, n));
    }
    std::shared_ptr<Ppo> ppo(Ppo::load(bytes, &env.pool()).release());
    ActorCritic& pi = ppo->policy();
    if (pi.obs_dim() != env.obs_dim() || pi.act_dim() != env.act_dim())
      throw std::runtime_error("the checkpoint's policy does not fit this env's spaces");
    return std::shared_ptr<BatchPolicy>(ppo, &pi);
  });
}

}  // namespace tp::shell
