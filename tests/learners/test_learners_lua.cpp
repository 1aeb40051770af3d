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

TEST(LearnersLua, BehaviourCloningAndEvaluation) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  ASSERT_EQ(run(L, std::string(kSetup) + "return 'ok'"), "ok");
  EXPECT_EQ(run(L, R"(
    local st = agent:bc{steps = 8 * 512, epochs = 5}
    assert(st.val_rows > 0 and st.val_loss < st.train_loss * 10)
    assert(st.val_agreement > 0.3, "agreement " .. st.val_agreement)
    local act, v = agent:act(env:observation())
    assert(act.shape[1] == 8 and act.shape[2] == 3)
    local eps = taskphase.evaluate("tank", {policy = agent, episodes = 2,
                                            config = {episode_steps = 64, opponent = false}})
    assert(#eps == 2)
    return "ok")"),
            "ok");
}

}  // namespace
}  // namespace tp::shell
