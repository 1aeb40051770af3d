// Data-parallel AIRL on ranks that are threads of one process: K ranks, each with its share of
// the rollout and of the demonstrations, against one discriminator on the whole of both.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "learners/actor_critic.h"
#include "learners/airl.h"
#include "learners/expert_buffer.h"
#include "parallel_test_util.h"
#include "tests/airl/track_domain.h"
#include "thread_ranks.h"

namespace tp {
namespace {

// No episode ends inside the rollouts (limit > T): the instance slices then carry every s'
// (slice_instances does not copy final observations).
constexpr int kN = 16, kT = 32, kLimit = 1000;

std::unique_ptr<VecEnv> track_env(int n, uint64_t seed) {
  return std::make_unique<VecEnv>(std::make_unique<testing::TrackDomain>(n, kLimit), seed, 1);
}

// normalize_obs = false: the constructor fits the input statistics on the rank's own
// demonstrations, so shares of one buffer would give each rank its own; runs give every rank the
// same demonstrations (the demo seed derives from the discriminator's), tested below.
AirlDef def_for(int batch, double grad_penalty, bool normalize_obs = false) {
  AirlDef d;
  d.normalize_obs = normalize_obs;
  d.obs_dim = d.act_dim = 1;
  d.n_envs = kN;
  d.hidden = {32, 32};
  d.lr = 1e-3;
  d.batch = batch;
  d.grad_penalty = grad_penalty;
  d.seed = 7;
  return d;
}

// The policy whose log-probabilities enter the discriminator's logits: the same on every rank.
ActorCriticDef policy_def() {
  ActorCriticDef d;
  d.obs_dim = d.act_dim = 1;
  d.hidden = {16, 16};
  d.seed = 12;
  return d;
}

struct Result {
  std::vector<float> grads, params;
  double loss = 0;
};

// One discriminator step on the whole rollout and the whole demonstration buffer: with batch =
// every row, the step reads each row once, so K ranks reading their shares read the same rows.
TEST(ParallelAirl, RanksEqualOneProcessOnTheConcatenatedBatch) {
  auto env = track_env(kN, 11);
  env->reset();
  ActorCritic policy(policy_def(), nullptr);
  RolloutCollector collector(kN, 1, 13);
  Rollout ro;
  collector.collect(*env, policy, nullptr, kT, ro);
  const ExpertBuffer full_expert = ExpertBuffer::collect(*track_env(kN, 14), int64_t(kN) * kT);
  ASSERT_EQ(full_expert.size(), int64_t(kN) * kT);
  const int B = kN * kT;

  // The penalty's random directions come from each rank's own stream, so it is compared
  // without (0) only; with it the ranks must still agree with each other.
  for (double gp : {0.0, 1.0})
    for (int K : {2, 4}) {
      Airl full(def_for(B, gp), std::make_shared<ExpertBuffer>(full_expert));
      const AirlAccuracy af = full.train_step(ro, policy);
      const std::vector<float> gf(full.discriminator().grads().begin(),
                                  full.discriminator().grads().end());
      const std::vector<float> pf(full.discriminator().params().begin(),
                                  full.discriminator().params().end());
      std::vector<Result> out(K);
      testing::ThreadRanks ranks(K);
      ranks.run([&](int k, Communicator& comm) {
        const Rollout mine = testing::slice_instances(ro, k * kN / K, kN / K);
        auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::from_rollout(
            testing::slice_instances(full_expert.data(), k * kN / K, kN / K)));
        AirlDef d = def_for(B, gp);
        d.n_envs = kN / K;
        Airl a(d, expert);
        a.set_communicator(&comm);
        out[k].loss = a.train_step(mine, policy).loss;
        out[k].grads.assign(a.discriminator().grads().begin(), a.discriminator().grads().end());
        out[k].params.assign(a.discriminator().params().begin(), a.discriminator().params().end());
      });
      for (int k = 1; k < K; ++k) {
        EXPECT_EQ(out[k].params, out[0].params) << "rank " << k << " of " << K << ", gp " << gp;
        EXPECT_EQ(out[k].grads, out[0].grads) << "the averaged gradient on every rank";
      }
      if (gp > 0) continue;
      double loss = 0;  // each rank's loss is its share's, weighted by its own 1 / M
      for (const Result& r : out) loss += r.loss / K;
      const double dg = testing::relative_max_diff(out[0].grads, gf);
      const double dp = testing::relative_max_diff(out[0].params, pf);
      std::printf("[K=%d] gradient rel diff %.3g, parameters rel diff %.3g\n", K, dg, dp);
      // Float rounding of a different summation order, whose size moves with the buffers'
      // alignment: 5.7e-7 for the parameters in the Release build every time, 5.7e-7 to 1.2e-6
      // over six runs under AddressSanitizer (its allocator places buffers differently each
      // run), so both bounds are 1e-5.
      EXPECT_LT(dg, 1e-5) << K;
      EXPECT_LT(dp, 1e-5) << K;
      EXPECT_NEAR(loss, af.loss, 1e-5 * (1 + std::abs(af.loss)));
    }
}

// As in a run: every rank holds the same demonstrations and its own rollouts, and trains through
// process() (the first rollout's statistics merged into the input normaliser, sampling from each
// rank's own stream); the ranks keep one discriminator and one normaliser.
TEST(ParallelAirl, RanksWithTheSameDemonstrationsKeepOneDiscriminator) {
  const int K = 2;
  auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(kN, 14), 2048));
  std::vector<Result> out(K);
  std::vector<std::vector<double>> means(K);
  testing::ThreadRanks ranks(K);
  ranks.run([&](int k, Communicator& comm) {
    auto env = track_env(kN / K, 100 + k);  // each rank its own episodes
    env->reset();
    ActorCritic policy(policy_def(), nullptr);
    RolloutCollector collector(kN / K, 1, 200 + k);
    Rollout ro;
    AirlDef d = def_for(256, 0.0, true);
    d.n_envs = kN / K;
    Airl a(d, expert);
    a.set_communicator(&comm);
    for (int it = 0; it < 3; ++it) {
      collector.collect(*env, policy, nullptr, kT, ro);
      a.process(ro, policy, 0.5);
    }
    out[k].params.assign(a.discriminator().params().begin(), a.discriminator().params().end());
    means[k] = a.obs_normalizer().stats().mean();
    out[k].loss = a.stats().disc_loss;
  });
  EXPECT_EQ(out[1].params, out[0].params);
  EXPECT_EQ(means[1], means[0]);
  EXPECT_EQ(out[1].loss, out[0].loss) << "the statistics are averaged over the ranks";
}

}  // namespace
}  // namespace tp
