// Learning tests on the project's own tank domain: PPO reaches the enemy flag; BC clones the
// scripted demonstrator.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "engine/registry.h"
#include "learners/bc.h"
#include "learners/ppo.h"

namespace tp {
namespace {

// Newest frame of the 4-frame tank observation (tank.md §10): entries 102..135.
constexpr int kNewest = 102;
// Pixels from blue to the red (enemy) flag, from the observation's |dx|/800, |dy|/800 features;
// 0 once blue carries it.
double flag_distance(const float* obs) {
  const double dx = obs[kNewest + 13] * 800.0, dy = obs[kNewest + 14] * 800.0;
  return std::sqrt(dx * dx + dy * dy);
}
bool carries_flag(const float* obs) {
  return obs[kNewest + 0] > 0.5f;
}

Config tank_alone(int steps) {
  Config c;
  c.set("opponent", false);
  c.set("episode_steps", double(steps));
  return c;
}

// Share of episodes in which the blue tank, driven by the policy's mean action alone, picks up
// the enemy flag within the time limit.
double pickup_rate(BatchPolicy& policy, int episodes, int steps) {
  auto env = std::make_unique<VecEnv>(make_domain("tank", episodes, tank_alone(steps)), 999, 2);
  RolloutCollector col(episodes, env->act_dim(), 3);
  Rollout ro;
  col.collect(*env, policy, nullptr, steps, ro, true);
  int picked = 0;
  for (int i = 0; i < episodes; ++i) {
    bool got = false;
    for (int t = 0; t < steps && !got; ++t) got = carries_flag(ro.next_obs(t, i));
    picked += got;
  }
  return double(picked) / episodes;
}

// The tank alone in the arena, rewarded for closing in on the enemy flag (the change of the
// observed distance, in units of 100 px) and for picking it up (+1): from a random policy that
// never gets there, PPO learns to drive to it.
TEST(PpoLearningTank, TankAloneReachesEnemyFlag) {
  const int N = 32, T = 64, steps = 600;
  auto env = std::make_unique<VecEnv>(make_domain("tank", N, tank_alone(steps)), 11, 2);
  Config c;
  c.set("hidden", std::vector<double>{64, 64});
  c.set("lr", 1e-3);
  c.set("epochs", 4.0);
  c.set("minibatch", 512.0);
  c.set("gamma", 0.98);
  c.set("ent_coef", 0.0);
  c.set("seed", 2.0);
  PpoDef d = read_ppo_def(c, env->obs_dim(), env->act_dim());
  c.reject_unknown("tank test");
  Ppo ppo(d, N, &env->pool());
  const double before = pickup_rate(ppo.policy(), 32, steps);
  RolloutCollector col(N, env->act_dim(), 5);
  Rollout ro;
  for (int it = 0; it < 60; ++it) {
    col.collect(*env, ppo.policy(), nullptr, T, ro);
    for (int t = 0; t < T; ++t)
      for (int i = 0; i < N; ++i) {
        const size_t k = size_t(t) * N + i;
        const float* s = &ro.obs[k * ro.obs_dim];
        const float* s2 = ro.next_obs(t, i);
        const bool pickup = !carries_flag(s) && carries_flag(s2);
        ro.rewards[k] =
            pickup
                ? 1.0f
                : (carries_flag(s) ? 0.0f : float((flag_distance(s) - flag_distance(s2)) / 100.0));
      }
    ppo.update(ro);
  }
  const double after = pickup_rate(ppo.policy(), 32, steps);
  std::printf("pickup rate of the mean action: %.3f before, %.3f after training\n", before, after);
  EXPECT_LT(before, 0.1);
  EXPECT_GE(after, 0.6);
}

// Behaviour cloning of the scripted blue demonstrator (no random injection) reaches at least 80%
// action agreement on held-out episodes: every action dimension within 0.1.
TEST(BehaviourCloningTank, DemonstratorActionAgreement) {
  const int N = 16, T = 1024;
  auto env = std::make_unique<VecEnv>(make_domain("tank", N, tank_alone(512)), 21, 2);
  ActorCriticDef d;
  d.obs_dim = env->obs_dim();
  d.act_dim = env->act_dim();
  d.hidden = {128, 128};
  d.seed = 6;
  ActorCritic pi(d, &env->pool());
  ControlMixerDef md;
  md.beta = 0.0;
  md.demo_random_prob = 0.0;
  ControlMixer mixer(env->spec(), N, 8, md);
  RolloutCollector col(N, env->act_dim(), 9);
  Rollout ro;
  col.collect(*env, pi, &mixer, T, ro);
  BcData data;
  data.obs_dim = d.obs_dim;
  data.act_dim = d.act_dim;
  data.obs = ro.obs;
  data.act = ro.actions;
  std::vector<int64_t> ep(N, 0);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      const size_t k = size_t(t) * N + i;
      data.episode.push_back(int64_t(i) * 1000 + ep[i]);
      if (ro.terminated[k] || ro.truncated[k]) ++ep[i];
    }
  BcDef bd;
  bd.epochs = 15;
  bd.lr = 1e-3;
  const BcStats st = behaviour_clone(pi, data, bd);
  EXPECT_GT(st.val_rows, 1000);
  std::printf("action agreement %.3f, validation loss %.5f\n", st.val_agreement, st.val_loss);
  EXPECT_GE(st.val_agreement, 0.8) << "validation loss " << st.val_loss;
}

}  // namespace
}  // namespace tp
