// The pendulum from Lua on a real VM: listed, made by name with its options, stepped, evaluated
// and trained for one PPO iteration.
#include <gtest/gtest.h>

#include <string>

#include "shell/lua_state.h"
#include "tests/shell/run_lua_chunk.h"

namespace tp::shell {
namespace {

TEST(PendulumLua, MadeSteppedEvaluatedAndTrainedByName) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  EXPECT_EQ(run_lua_chunk(L, R"(
    local names = table.concat(taskphase.domains(), " ")
    assert(names:find("pendulum"), names)
    local env = taskphase.make("pendulum", {n = 4, seed = 3, threads = 2, g = 9.81})
    assert(env.obs_dim == 3 and env.act_dim == 1 and env.max_episode_steps == 200)
    assert(env.episode_keys[1] == "score")
    for _ = 1, 200 do env:step(env:demonstrator()) end
    local eps = env:episodes()
    assert(#eps == 4, #eps)
    for _, e in ipairs(eps) do
      assert(e.length == 200 and not e.terminated and e.score == e["return"], "episode")
    end
    env:set_param("all", "max_steps", 50)
    assert(env:get_param(2, "max_steps") == 50)
    local ev = taskphase.evaluate("pendulum", {policy = "demonstrator", episodes = 8, seed = 1})
    assert(#ev == 8 and ev[1].score > -400, "evaluate")
    local agent = taskphase.ppo(env, {hidden = {16, 16}, minibatch = 100, epochs = 1, seed = 2})
    local s = agent:iterate{steps = 4 * 50}
    assert(s.episodes == 4 and type(s.score) == "number", "iterate")
    return "ok")"),
            "ok");
  const std::string err = run_lua_chunk(L, "taskphase.make('pendulum', {gravity = 9.81})");
  EXPECT_NE(err.find("unknown config key 'gravity' for domain 'pendulum'"), std::string::npos)
      << err;
}

}  // namespace
}  // namespace tp::shell
