// Reward-phasing health check on pick-and-place: after its first updates the dense reward ranks
// the demonstrator's transitions above a random policy's.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "core/config.h"
#include "engine/registry.h"
#include "learners/actor_critic.h"
#include "learners/airl.h"
#include "learners/expert_buffer.h"
#include "learners/ppo.h"

namespace tp {
namespace {

// Measured after 30 updates (Release): 0.953 with these seeds, 0.952 with env seeds 11/12/13 and
// discriminator seed 7; after 10 updates only 0.88 and 0.43, so the check waits for 30. The
// dense reward is f, so R_d and f rank alike.
constexpr double kMinAuc = 0.9;

// The quick preset's arm reward-phasing settings (scripts/lib/presets.lua): 16 instances, 1024
// steps per update, the learner and discriminator options named there.
Config ppo_options() {
  Config c;
  c.set("hidden", std::vector<double>{128, 128});
  c.set("topology", std::string("separate"));
  c.set("gamma", 0.98);
  c.set("lam", 0.95);
  c.set("lr", 3e-4);
  c.set("ent_coef", 0.005);
  c.set("epochs", 4.0);
  c.set("minibatch", 1024.0);
  c.set("value_clip", false);
  c.set("max_grad_norm", 10.0);
  c.set("seed", 1.0);
  return c;
}

TEST(AirlPickPlace, DenseRewardRanksTheDemonstratorAboveARandomPolicy) {
  const int N = 16, T = 64, updates = 30;
  Config dom;
  dom.set("end_on_fall", false);
  auto env = std::make_unique<VecEnv>(make_domain("pickplace", N, dom), 1, 1);
  auto demo_env = std::make_unique<VecEnv>(make_domain("pickplace", 64, dom), 2, 1);
  auto random_env = std::make_unique<VecEnv>(make_domain("pickplace", N, dom), 3, 1);
  // 256 episodes of 50 steps, the quick preset's demonstrations.
  auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*demo_env, 256 * 50));
  Ppo ppo(read_ppo_def(ppo_options(), env->obs_dim(), env->act_dim()), N, nullptr);
  Config ac;
  ac.set("gamma", 0.98);
  ac.set("dense_form", std::string("f"));
  ac.set("input_noise", 1.0);
  ac.set("skip_above", 0.8);
  ac.set("lr", 7e-5);
  ac.set("seed", 1.0);
  Airl airl(read_airl_def(ac, env->obs_dim(), env->act_dim(), N), expert);
  RolloutCollector col(N, env->act_dim(), 4);
  env->reset();
  Rollout ro;
  // A random policy: a fresh Gaussian policy (unit sigma, near-zero mean) on other episodes.
  ActorCriticDef rd;
  rd.obs_dim = env->obs_dim();
  rd.act_dim = env->act_dim();
  rd.hidden = {64, 64};
  rd.seed = 99;
  ActorCritic random_policy(rd, nullptr);
  RolloutCollector rcol(N, env->act_dim(), 5);
  random_env->reset();
  Rollout rro;
  rcol.collect(*random_env, random_policy, nullptr, T, rro);
  Airl::RankingAuc auc;
  for (int it = 1; it <= updates; ++it) {
    col.collect(*env, ppo.policy(), nullptr, T, ro);
    airl.process(ro, ppo.policy(), 0.0);
    ppo.update(ro);
    if (it % 10 == 0) {
      auc = airl.auc_against(rro, ppo.policy(), 4096);
      std::printf("after %d updates: AUC demonstrator vs random policy: R_d %.4f, f %.4f; "
                  "vs the agent's rollout (logged): R_d %.4f, f %.4f\n",
                  it, auc.dense, auc.f, airl.stats().dense_auc, airl.stats().f_auc);
    }
  }
  EXPECT_GE(auc.dense, kMinAuc);
  EXPECT_GE(auc.f, kMinAuc);
}

}  // namespace
}  // namespace tp
