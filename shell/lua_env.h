// Lua bindings of the batched core: taskphase.make, env methods, taskphase.evaluate.
#pragma once

#include <lua.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "batch/policy.h"
#include "batch/vec_env.h"

namespace tp::lua {

// The env userdata (metatable "taskphase.Env").
struct LuaEnv {
  std::unique_ptr<VecEnv> env;
  std::string name;
  Config config;  // the options it was made with, for env:config() and the results store
};

LuaEnv& check_env(lua_State* L, int idx);

// Pushes one finished episode as a table {instance, episode, return, length, terminated, <info
// keys>}.
void push_episode(lua_State* L, const DomainSpec& spec, const EpisodeRecord& r);
void push_episode(lua_State* L, const std::vector<std::string>& keys, const EpisodeRecord& r);
LuaEnv* test_env(lua_State* L, int idx);

// Learner modules teach taskphase.evaluate how a Lua value (an agent userdata, a checkpoint
// path...) becomes a policy for `env`. A resolver returns nullptr for values it does not handle.
using PolicyResolver =
    std::function<std::shared_ptr<BatchPolicy>(lua_State* L, int idx, VecEnv& env)>;
void register_policy_resolver(PolicyResolver resolver);

}  // namespace tp::lua

namespace tp::shell {
void open_env_module(lua_State* L);  // taskphase.make / taskphase.evaluate / taskphase.domains
}
