// AIRL from Lua on a real VM: taskphase.airl, agent:iterate{reward=}, stats, reward, save/load.
#include <gtest/gtest.h>

#include <string>

#include "shell/lua_state.h"
#include "tests/shell/run_lua_chunk.h"

namespace tp::shell {
namespace {

std::string run(lua_State* L, const std::string& code) {
  return run_lua_chunk(L, code);
}

const char* kSetup = R"(
  env = taskphase.make("tank", {n = 4, seed = 1, episode_steps = 64, threads = 1})
  agent = taskphase.ppo(env, {hidden = {32, 32}, seed = 2})
  airl = taskphase.airl(env, {demos = 4, demo_transitions = 1024, batch = 256, seed = 3,
                              gamma = 0.99, dense_scale = 0.5})
)";

TEST(AirlLua, IterateWithTheRewardHookReportsDiscriminatorStats) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_EQ(run(L, R"(
    local st = agent:iterate{steps = 4 * 32, reward = airl, reward_beta = 0.25}
    local s = airl:stats()
    assert(s.disc_steps == 4, "4 discriminator steps per rollout")
    assert(s.disc_updates == 4)
    for _, k in ipairs{"disc_loss", "disc_acc_expert", "disc_acc_policy", "dense_reward_mean"} do
      assert(type(s[k]) == "number", k)
      assert(st[k] == s[k], "iterate reports " .. k)
    end
    assert(s.dense_reward_mean > 0, "softplus reward is positive")
    assert(s.dense_weight == 0.75 and st.reward_beta == 0.25)
    assert(s.dense_scale == 0.5 and airl:config().dense_scale == 0.5)
    assert(s.demo_transitions == 1024)
    st = agent:iterate{steps = 4 * 32, reward = airl, reward_beta = 1}
    s = airl:stats()
    assert(s.disc_steps == 0 and s.disc_updates == 4, "frozen at reward_beta = 1")
    assert(s.dense_reward_mean == 0)
    return "ok")"),
            "ok");
}

TEST(AirlLua, RewardSaveAndLoad) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_EQ(run(L, R"(
    agent:iterate{steps = 4 * 32, reward = airl, reward_beta = 0}
    local obs = env:reset()
    local act = env:demonstrator()
    local nobs = env:step(act)
    local r, f = airl:reward(obs, act, nobs, {-4, -4, -4, -4})
    assert(#r == 4 and #f == 4)
    for i = 1, 4 do assert(r[i] >= 0) end
    local bytes = airl:save()
    local b = taskphase.load_airl(bytes, env)
    assert(b:save() == bytes, "round trip is byte-identical")
    local r2 = b:reward(obs, act, nobs, {-4, -4, -4, -4})
    for i = 1, 4 do assert(r2[i] == r[i]) end
    -- In place, as a resumed run does: a discriminator made with another seed (so other
    -- demonstrations) takes over the saved one whole, demonstrations included.
    local c = taskphase.airl(env, {demos = 4, demo_transitions = 1024, batch = 256, seed = 9})
    c:load(bytes)
    assert(c:save() == bytes, "airl:load restores the saved state")
    airl:set{lr = 7e-5}
    assert(airl:config().lr == 7e-5 and airl:stats().disc_lr == 7e-5)
    local other = taskphase.make("tank", {n = 2, seed = 1, episode_steps = 64})
    local ok, err = pcall(taskphase.load_airl, bytes, other)
    assert(not ok and err:find("n=4"), err)
    -- A changed byte anywhere in the content is refused before the state is decoded (and before
    -- any demonstrations are collected for it); both loaders say so.
    local function flip(s, i)
      return s:sub(1, i - 1) .. string.char((s:byte(i) + 1) % 256) .. s:sub(i + 1)
    end
    for _, at in ipairs{30, #bytes // 2, #bytes} do
      ok, err = pcall(taskphase.load_airl, flip(bytes, at), env)
      assert(not ok and err:find("AIRL state is damaged", 1, true), tostring(err))
      ok, err = pcall(c.load, c, flip(bytes, at))
      assert(not ok and err:find("AIRL state is damaged", 1, true), tostring(err))
    end
    assert(c:save() == bytes, "a refused load leaves the discriminator as it was")
    return "ok")"),
            "ok");
}

TEST(AirlLua, BadOptionsAreRejectedByName) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_NE(run(L, "taskphase.airl(env, {dense_form = 'exp'})").find("dense_form"),
            std::string::npos);
  EXPECT_NE(run(L, "taskphase.airl(env, {mixer = 'always'})").find("mixer"), std::string::npos);
  EXPECT_NE(run(L, "taskphase.airl(env, {demoz = 3})").find("demoz"), std::string::npos);
  EXPECT_NE(run(L, "agent:iterate{steps = 4, reward = airl}").find("reward_beta"),
            std::string::npos);
  EXPECT_NE(run(L, "agent:iterate{steps = 4, reward = {}, reward_beta = 0}").find("taskphase.airl"),
            std::string::npos);
  EXPECT_NE(run(L, "taskphase.load_airl('junk', env)").find("AIRL"), std::string::npos);
  // Terabytes of demonstrations (inside the accepted range) are refused before anything is
  // allocated, with the size asked for and the limit, not by the out-of-memory killer.
  const std::string big =
      run(L, "taskphase.airl(env, {demos = 4, demo_envs = 4096, demo_transitions = 2^34})");
  EXPECT_NE(big.find("17179869184 demonstration transitions needs "), std::string::npos) << big;
  EXPECT_NE(big.find("MB, more than the"), std::string::npos) << big;
}

}  // namespace
}  // namespace tp::shell
