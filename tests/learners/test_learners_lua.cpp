// The PPO agent from Lua on a real VM: options by name, iterate statistics, checkpoints, BC.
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
  env = taskphase.make("tank", {n = 8, seed = 1, episode_steps = 64, opponent = false})
  agent = taskphase.ppo(env, {hidden = {32, 32}, lr = 1e-3, epochs = 2, minibatch = 128,
                              value_clip = true, seed = 4})
)";

TEST(LearnersLua, IterateReportsStatisticsAndMixesControl) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_EQ(run(L, R"(
    local s = agent:iterate{steps = 8 * 64, beta = 0.5, mixer = "random_step"}
    for _, k in ipairs{"policy_loss", "value_loss", "entropy", "approx_kl", "clip_frac",
                       "explained_variance", "grad_norm", "demo_share", "demo_rho_mean",
                       "samples_per_s", "wall_seconds", "update_samples_per_s"} do
      assert(type(s[k]) == "number", k)
    end
    assert(s.env_steps == 512 and s.iteration == 1 and s.episodes == 8, "8 episodes of 64")
    assert(type(s.mean_return) == "number" and type(s.score) == "number")
    assert(math.abs(s.demo_share - 0.5) < 0.1, "half the steps are the demonstrator's")
    local p = agent:iterate{steps = 512}
    assert(p.demo_share == 0 and p.demo_rho_mean == 0, "beta = 1: agent only")
    return "ok")"),
            "ok");
}

TEST(LearnersLua, OptionsAreRejectedByName) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  auto err = [&](const std::string& code) { return run(L, code + " return 'no error'"); };
  EXPECT_NE(err("taskphase.ppo(env, {hiden = {3}})").find("hiden"), std::string::npos);
  EXPECT_NE(err("taskphase.ppo(env, {clip = 50})").find("clip"), std::string::npos);
  EXPECT_NE(err("agent:iterate{steps = 100}").find("multiple"), std::string::npos);
  EXPECT_NE(err("agent:iterate{beta = 2}").find("beta"), std::string::npos);
  EXPECT_NE(err("agent:set{lr = -1}").find("lr"), std::string::npos);
  EXPECT_NE(err("agent:set{lrate = 1}").find("lrate"), std::string::npos);
}

// A checkpoint (blob) plus the env's state resume training bit-identically, collector noise,
// control mixer and all.
TEST(LearnersLua, CheckpointResumesBitIdentically) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_EQ(run(L, R"(
    agent:iterate{steps = 512, beta = 0.5}
    local blob, es = agent:checkpoint(), env:save_state()
    agent:iterate{steps = 512, beta = 0.5}
    local a = agent:iterate{steps = 512, beta = 0.7}
    local want = agent:checksum()
    env:load_state(es)
    local b = taskphase.load(blob, env)
    b:iterate{steps = 512, beta = 0.5}
    local s = b:iterate{steps = 512, beta = 0.7}
    assert(b:checksum() == want, "checksums differ: " .. b:checksum() .. " vs " .. want)
    assert(s.policy_loss == a.policy_loss and s.demo_share == a.demo_share)
    local path = os.tmpname()
    b:save(path)
    local c = taskphase.load(path, env)
    os.remove(path)
    assert(c:checksum() == b:checksum())
    return "ok")"),
            "ok");
}

// Agent checkpoints and env states carry a checksum: one changed byte anywhere in the content is
// refused by name before anything is decoded, and nothing of the live agent or env changes.
TEST(LearnersLua, DamagedCheckpointsAndEnvStatesAreRefusedByName) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_EQ(run(L, R"(
    agent:iterate{steps = 512, beta = 0.5}
    local blob, es = agent:checkpoint(), env:save_state()
    local function flip(s, i)
      return s:sub(1, i - 1) .. string.char((s:byte(i) + 1) % 256) .. s:sub(i + 1)
    end
    local before = agent:checksum()
    for _, at in ipairs{30, #blob // 2, #blob} do
      local ok, err = pcall(taskphase.load, flip(blob, at), env)
      assert(not ok and err:find("PPO checkpoint is damaged", 1, true), tostring(err))
    end
    for _, at in ipairs{30, #es // 2, #es} do
      local ok, err = pcall(env.load_state, env, flip(es, at))
      assert(not ok and err:find("env state is damaged", 1, true), tostring(err))
    end
    local ok, err = pcall(taskphase.load, blob:sub(1, #blob - 1), env)
    assert(not ok and err:find("PPO checkpoint is damaged", 1, true), tostring(err))
    assert(agent:checksum() == before, "the agent is unchanged")
    env:load_state(es)
    assert(taskphase.load(blob, env):checksum() == before, "the intact checkpoint loads")
    return "ok")"),
            "ok");
}

TEST(LearnersLua, BehaviourCloningAndEvaluation) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  // Cloning moves the agent's action towards the demonstrator's: measured on the states of a
  // fixed second batch, the mean gap |clip(mean) - demonstrator| before and after.
  EXPECT_EQ(run(L, R"(
    probe = taskphase.make("tank", {n = 16, seed = 9, episode_steps = 64, opponent = false})
    for _ = 1, 20 do probe:step(probe:demonstrator()) end
    function gap()
      local a, d = agent:act(probe:observation()), probe:demonstrator()
      local s = 0
      for i = 1, 16 do
        for j = 1, 3 do s = s + math.abs(math.max(-1, math.min(1, a[i][j])) - d[i][j]) end
      end
      return s / 48
    end
    local before = gap()
    local st = agent:bc{steps = 8 * 512, epochs = 5}
    local after = gap()
    -- Measured: gap 0.752 before, 0.089 after; agreement 0.826; val/train loss 0.83.
    assert(before > 0.5 and after < 0.2 and after < before / 4,
           ("gap %.3f -> %.3f"):format(before, after))
    assert(st.val_agreement > 0.6, "agreement " .. st.val_agreement)
    assert(st.val_loss < 1.5 * st.train_loss, "validation loss " .. st.val_loss)
    -- Every demonstration step is a row, split by episode into training and validation.
    assert(st.train_rows + st.val_rows == 8 * 512 and st.val_rows > 0)
    return "ok")"),
            "ok");
  EXPECT_EQ(run(L, R"(
    local act = agent:act(env:observation())
    assert(act.shape[1] == 8 and act.shape[2] == 3)
    -- Evaluation plays the first episode of each of 2 fresh instances with the cloned agent:
    -- deterministic, so twice the same numbers, and each game runs to its 64-step limit.
    local opts = {policy = agent, episodes = 2, seed = 5,
                  config = {episode_steps = 64, opponent = false}}
    local e1, e2 = taskphase.evaluate("tank", opts), taskphase.evaluate("tank", opts)
    assert(#e1 == 2 and #e2 == 2)
    local keys = {}
    for k in pairs(e1[1]) do keys[#keys + 1] = k end
    table.sort(keys)
    for i = 1, 2 do
      assert(e1[i].length == 64, "length " .. tostring(e1[i].length))
      for _, k in ipairs(keys) do assert(e1[i][k] == e2[i][k], k) end
    end
    assert(#keys >= 10, table.concat(keys, ","))
    return "ok")"),
            "ok");
}

}  // namespace
}  // namespace tp::shell
