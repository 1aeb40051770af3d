// AIRL: discriminator gradients, shaping and done rules, labels, separation, mixing, checkpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "core/rng.h"
#include "engine/registry.h"
#include "learners/actor_critic.h"
#include "learners/airl.h"
#include "learners/expert_buffer.h"
#include "tests/airl/track_domain.h"

namespace tp {
namespace {

using testing::TrackDomain;

std::unique_ptr<VecEnv> track_env(int n, uint64_t seed, int limit = 16, int threads = 1,
                                  double terminate_at = 0.0) {
  return std::make_unique<VecEnv>(std::make_unique<TrackDomain>(n, limit, terminate_at), seed,
                                  threads);
}

ActorCriticDef small_policy_def(int obs_dim, int act_dim, uint64_t seed) {
  ActorCriticDef d;
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  d.hidden = {16, 16};
  d.seed = seed;
  return d;
}

AirlDef small_airl_def(int obs_dim, int act_dim, int n_envs, uint64_t seed) {
  AirlDef d;
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  d.n_envs = n_envs;
  d.hidden = {32, 32};
  d.lr = 1e-3;
  d.batch = 256;
  d.seed = seed;
  return d;
}

// Random transitions for the double-precision discriminator checks.
struct Batch {
  int M, od;
  std::vector<double> s, s2, logp;
  std::vector<uint8_t> done, label;
};

Batch random_batch(int M, int od, uint64_t seed) {
  Batch b{M, od, {}, {}, {}, {}, {}};
  Rng rng(seed);
  for (int k = 0; k < M * od; ++k) {
    b.s.push_back(rng.uniform(-1.5, 1.5));
    b.s2.push_back(rng.uniform(-1.5, 1.5));
  }
  for (int j = 0; j < M; ++j) {
    b.logp.push_back(rng.uniform(-3.0, 0.5));
    b.done.push_back(j % 3 == 1);
    b.label.push_back(j % 2);
  }
  return b;
}

double loss_at(AirlDiscriminator<double>& d, const Batch& b) {
  d.forward(b.s.data(), b.s2.data(), b.done.data(), b.logp.data(), b.M);
  // loss_and_grad also writes gradients; the value is what matters here.
  return d.loss_and_grad(b.done.data(), b.label.data(), b.M);
}

TEST(AirlDiscriminator, BinaryCrossEntropyGradientMatchesFiniteDifferences) {
  AirlDiscriminator<double> d(5, {7, 7}, 0.9);
  d.init(3);
  const Batch b = random_batch(12, 5, 11);
  loss_at(d, b);
  const AlignedVector<double> g = d.grads();
  std::vector<double> fd(g.size());
  const double h = 1e-6;
  for (size_t k = 0; k < g.size(); ++k) {
    const double keep = d.params()[k];
    d.params()[k] = keep + h;
    const double up = loss_at(d, b);
    d.params()[k] = keep - h;
    const double down = loss_at(d, b);
    d.params()[k] = keep;
    fd[k] = (up - down) / (2 * h);
  }
  double diff = 0, ng = 0, nfd = 0, ng_g = 0, ng_h = 0;
  for (size_t k = 0; k < g.size(); ++k) {
    diff += (fd[k] - g[k]) * (fd[k] - g[k]);
    ng += g[k] * g[k];
    nfd += fd[k] * fd[k];
    (k < d.h_offset() ? ng_g : ng_h) += g[k] * g[k];
  }
  const double rel = std::sqrt(diff) / std::max({std::sqrt(nfd), std::sqrt(ng), 1e-12});
  EXPECT_LT(rel, 1e-6) << "relative error of the analytic gradient";
  EXPECT_GT(ng_g, 1e-8) << "g receives gradient";
  EXPECT_GT(ng_h, 1e-8) << "h receives gradient";
  EXPECT_EQ(g.size(), 2u * (5 * 7 + 7 + 7 * 7 + 7 + 7 + 1));
}

TEST(AirlDiscriminator, TwoLanesWithTheBatchWeightsSumToTheWholeBatchGradient) {
  // What the lanes of Airl::train_step rely on: halves weighted by the whole batch's 1 / count.
  AirlDiscriminator<double> whole(5, {7, 7}, 0.9), lane(5, {7, 7}, 0.9);
  whole.init(8);
  lane.params() = whole.params();
  Batch b = random_batch(12, 5, 17);
  for (int j = 0; j < 12; ++j) b.label[j] = j >= 6;  // policy rows first, as in train_step
  const double loss = loss_at(whole, b);
  std::vector<double> sum(whole.grads().size(), 0.0);
  double lane_loss = 0;
  for (int half = 0; half < 2; ++half) {
    const int off = 6 * half;
    lane.forward(&b.s[off * 5], &b.s2[off * 5], &b.done[off], &b.logp[off], 6);
    lane_loss += lane.loss_and_grad(&b.done[off], &b.label[off], 6, 1.0 / 6, 1.0 / 6);
    for (size_t k = 0; k < sum.size(); ++k) sum[k] += lane.grads()[k];
  }
  EXPECT_NEAR(lane_loss, loss, 1e-12);
  for (size_t k = 0; k < sum.size(); ++k) ASSERT_NEAR(sum[k], whole.grads()[k], 1e-12);
}

TEST(AirlDiscriminator, LossIsTheLabelledCrossEntropy) {
  AirlDiscriminator<double> d(5, {7, 7}, 0.9);
  d.init(4);
  const Batch b = random_batch(10, 5, 12);
  const double loss = loss_at(d, b);
  double le = 0, lp = 0;
  int ne = 0, np = 0;
  for (int j = 0; j < b.M; ++j) {
    const double x = d.logit()[j];
    if (b.label[j]) {
      le += -std::log(1.0 / (1.0 + std::exp(-x)));
      ++ne;
    } else {
      lp += -std::log(1.0 - 1.0 / (1.0 + std::exp(-x)));
      ++np;
    }
  }
  EXPECT_NEAR(loss, le / ne + lp / np, 1e-12);
}

TEST(AirlDiscriminator, ExpertIsLabelOnePolicyLabelZero) {
  // A small gradient step on a lone expert-labelled sample raises its logit (towards D = 1); on a
  // lone policy-labelled sample it lowers it (towards D = 0).
  for (uint8_t label : {uint8_t(1), uint8_t(0)}) {
    AirlDiscriminator<double> d(5, {7, 7}, 0.9);
    d.init(5);
    Batch b = random_batch(1, 5, 13);
    b.label = {label};
    b.done = {0};
    const double loss0 = loss_at(d, b);
    const double before = d.logit()[0];
    EXPECT_NEAR(loss0, label ? softplus(-before) : softplus(before), 1e-12);
    for (size_t k = 0; k < d.params().size(); ++k) d.params()[k] -= 1e-3 * d.grads()[k];
    loss_at(d, b);
    if (label) {
      EXPECT_GT(d.logit()[0], before);
    } else {
      EXPECT_LT(d.logit()[0], before);
    }
  }
}

TEST(AirlDiscriminator, TerminalStateHasZeroPotential) {
  AirlDiscriminator<double> d(5, {7, 7}, 0.9);
  d.init(6);
  Batch b = random_batch(4, 5, 14);
  b.done = {1, 1, 0, 0};
  d.forward(b.s.data(), b.s2.data(), b.done.data(), b.logp.data(), b.M);
  std::vector<double> f1(d.f(), d.f() + b.M);
  for (int j = 0; j < b.M; ++j) {
    const double keep = b.done[j] ? 0.0 : 0.9;
    EXPECT_DOUBLE_EQ(f1[j], d.g_out(j) + keep * d.h_next_out(j) - d.h_out(j));
  }
  // A different s' leaves f unchanged at terminal steps and changes it elsewhere.
  for (double& v : b.s2) v = -v + 0.3;
  d.forward(b.s.data(), b.s2.data(), b.done.data(), b.logp.data(), b.M);
  EXPECT_EQ(d.f()[0], f1[0]);
  EXPECT_EQ(d.f()[1], f1[1]);
  EXPECT_NE(d.f()[2], f1[2]);
  EXPECT_NE(d.f()[3], f1[3]);
  // No gradient reaches h through a terminal s'.
  AirlDiscriminator<double> d2 = d;
  Batch t = random_batch(3, 5, 15);
  t.done = {1, 1, 1};
  const double l1 = loss_at(d2, t);
  for (double& v : t.s2) v *= -2.0;
  EXPECT_EQ(loss_at(d2, t), l1);
}

TEST(AirlDiscriminator, LogitIsFMinusLogPi) {
  AirlDiscriminator<double> d(5, {7, 7}, 0.9);
  d.init(7);
  Batch b = random_batch(6, 5, 16);
  d.forward(b.s.data(), b.s2.data(), b.done.data(), b.logp.data(), b.M);
  const std::vector<double> f(d.f(), d.f() + b.M);
  for (int j = 0; j < b.M; ++j) EXPECT_EQ(d.logit()[j], f[j] - b.logp[j]);
  for (double& v : b.logp) v -= 1.25;
  d.forward(b.s.data(), b.s2.data(), b.done.data(), b.logp.data(), b.M);
  for (int j = 0; j < b.M; ++j) {
    EXPECT_EQ(d.f()[j], f[j]) << "f does not depend on log pi";
    EXPECT_EQ(d.logit()[j], f[j] - b.logp[j]);
  }
}

TEST(AirlDenseReward, SoftplusAndLogitForms) {
  EXPECT_NEAR(dense_reward(DenseForm::softplus, 0.0, 1.0), std::log(2.0), 1e-15);
  EXPECT_NEAR(dense_reward(DenseForm::softplus, -40.0, 1.0), std::exp(-40.0), 1e-25);
  EXPECT_NEAR(dense_reward(DenseForm::softplus, 40.0, 2.0), 80.0, 1e-12);
  EXPECT_EQ(dense_reward(DenseForm::logit, -1.5, 0.5), -0.75);
  // softplus(logit) = -log(1 - D)
  const double x = 0.7, D = 1.0 / (1.0 + std::exp(-x));
  EXPECT_NEAR(dense_reward(DenseForm::softplus, x, 1.0), -std::log(1.0 - D), 1e-14);
}

TEST(ExpertBuffer, DefaultSizesFollowThePhasingSpec) {
  EXPECT_EQ(ExpertBuffer::default_demos(20480), 50);  // tank: 50 games
  EXPECT_EQ(ExpertBuffer::default_demos(50), 1024);   // arm: 1024 x 50 = 51,200 transitions
  EXPECT_EQ(ExpertBuffer::default_demos(1024), 50);
  EXPECT_THROW(ExpertBuffer::default_demos(0), std::invalid_argument);
}

TEST(ExpertBuffer, HoldsNoiseFreeDemonstratorTransitions) {
  auto env = track_env(4, 21, 10);
  const ExpertBuffer e = ExpertBuffer::collect(*env, 101);
  EXPECT_EQ(e.size(), 4 * 26);  // whole steps of all instances: ceil(101 / 4) = 26
  int truncations = 0;
  for (int64_t k = 0; k < e.size(); ++k) {
    EXPECT_EQ(e.action(k)[0], static_cast<float>(0.5 * e.obs(k)[0]));  // no injection, no noise
    EXPECT_FALSE(e.terminated(k));
    if (e.truncated(k)) {
      ++truncations;
      // s' is the episode's last observation, not the next episode's first.
      const int64_t next = k + 4;
      if (next < e.size()) {
        EXPECT_NE(e.next_obs(k), e.obs(next));
      }
    } else if (k + 4 < e.size()) {
      EXPECT_EQ(e.next_obs(k), e.obs(k + 4));
    }
  }
  EXPECT_EQ(truncations, 4 * 2);  // episodes of 10 steps ended at t = 9 and 19
  EXPECT_EQ(e.episodes().size(), 8u);
}

// A random policy's rollout on the track task.
struct PolicyRun {
  std::unique_ptr<VecEnv> env;
  ActorCritic policy;
  RolloutCollector collector;
  Rollout ro;
  PolicyRun(int n, uint64_t seed, int limit = 16, double terminate_at = 0.0)
      : env(track_env(n, seed, limit, 1, terminate_at)),
        policy(small_policy_def(1, 1, seed), nullptr),
        collector(n, 1, seed) {
    env->reset();
  }
  Rollout& collect(int T) {
    collector.collect(*env, policy, nullptr, T, ro);
    return ro;
  }
};

TEST(Airl, TruncationIsNotTermination) {
  PolicyRun run(8, 31, 10, 1.9);
  Rollout& ro = run.collect(40);
  auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(8, 32), 512));
  Airl airl(small_airl_def(1, 1, 8, 33), expert);
  airl.process(ro, run.policy, 0.0);
  int truncations = 0, terminations = 0;
  for (int t = 0; t < ro.T; ++t) {
    for (int i = 0; i < ro.N; ++i) {
      const size_t k = size_t(t) * ro.N + i;
      if (!ro.truncated[k] && !ro.terminated[k]) continue;
      const float* s = &ro.obs[k];
      const float* s2 = ro.next_obs(t, i);
      const uint8_t live = 0, dead = 1;
      float r_live, r_dead, f_live, f_dead;
      airl.reward(s, s2, &live, &ro.logp[k], 1, &r_live, &f_live);
      airl.reward(s, s2, &dead, &ro.logp[k], 1, &r_dead, &f_dead);
      // (Single-row and batched products may differ in the last bits, hence the tolerance.)
      ASSERT_GT(std::fabs(r_live - r_dead), 1e-3f);
      if (ro.truncated[k]) {
        ++truncations;
        EXPECT_NEAR(airl.last_dense()[k], r_live, 1e-5) << "a truncated s' keeps its potential";
      } else {
        ++terminations;
        EXPECT_NEAR(airl.last_dense()[k], r_dead, 1e-5) << "a terminal s' has potential 0";
      }
    }
  }
  EXPECT_GT(truncations, 0);
  EXPECT_GT(terminations, 0);
}

TEST(Airl, ExpertLogPiComesFromThePolicyWithoutGradient) {
  PolicyRun run(8, 41);
  Rollout& ro = run.collect(32);
  auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(8, 42), 512));
  Airl airl(small_airl_def(1, 1, 8, 43), expert);
  const std::vector<float> params = run.policy.params();
  std::fill(run.policy.grads().begin(), run.policy.grads().end(), 0.0f);
  airl.process(ro, run.policy, 0.0);
  EXPECT_EQ(run.policy.params(), params) << "the discriminator step never touches pi";
  for (float g : run.policy.grads()) ASSERT_EQ(g, 0.0f);
  // The stored behaviour log-prob of a policy sample is what the logit subtracts.
  const uint8_t live = 0;
  float r1, r2, f1, f2;
  const float lp = ro.logp[0], lp2 = lp - 2.0f;
  airl.reward(&ro.obs[0], ro.next_obs(0, 0), &live, &lp, 1, &r1, &f1);
  airl.reward(&ro.obs[0], ro.next_obs(0, 0), &live, &lp2, 1, &r2, &f2);
  EXPECT_EQ(f1, f2);
  EXPECT_FLOAT_EQ(r1, static_cast<float>(softplus(double(f1) - lp)));
  EXPECT_FLOAT_EQ(r2, static_cast<float>(softplus(double(f1) - lp2)));
  // log pi(a_E | s_E) is the diagonal Gaussian's density at the expert's action: mean from the
  // deterministic action, sigma from the log-std parameter (moved off its initial 0 so the
  // sigma terms count).
  run.policy.log_std()[0] = -0.7f;
  const float obs[2] = {0.5f, -1.25f}, acts[2] = {0.25f, 0.9f};
  float logp[2], mean[2], lp_mean[2], v[2];
  const float zero[2] = {0.0f, 0.0f};
  run.policy.log_prob(obs, acts, 2, logp);
  run.policy.act(obs, 2, zero, true, mean, lp_mean, v);
  for (int k = 0; k < 2; ++k) {
    const double sigma = std::exp(-0.7), z = (double(acts[k]) - mean[k]) / sigma;
    const double expect = -0.5 * z * z - std::log(sigma) - 0.5 * std::log(2.0 * M_PI);
    EXPECT_NEAR(logp[k], expect, 1e-5) << "sample " << k;
    // At its own mean the density is the peak, -log(sigma) - log(2 pi) / 2.
    EXPECT_NEAR(lp_mean[k], 0.7 - 0.5 * std::log(2.0 * M_PI), 1e-5) << "sample " << k;
  }
  EXPECT_GT(std::fabs(logp[0] - logp[1]), 1e-3) << "the two actions sit at different distances";
}

TEST(Airl, SeparatesTheDemonstratorFromARandomPolicy) {
  // Episodes of 64 steps: the demonstrator halves x every step, so after a few steps its states
  // sit near 0, which a state-only g can tell from the random policy's spread states.
  const int N = 16, L = 64;
  PolicyRun run(N, 51, L);
  auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(N, 52, L), 8192));
  Airl airl(small_airl_def(1, 1, N, 53), expert);
  // 120 rollouts of 1024 transitions, 4 steps each (measured: both sides pass 0.9 after ~60).
  const int iters = 120;
  for (int it = 0; it < iters; ++it) airl.process(run.collect(64), run.policy, 0.0);
  EXPECT_EQ(airl.stats().updates, iters * 4);
  EXPECT_GT(airl.stats().logit_expert, airl.stats().logit_policy);
  // Held out: fresh demonstrations, and a rollout of another randomly initialised policy.
  const ExpertBuffer held = ExpertBuffer::collect(*track_env(N, 54, L), 4096);
  PolicyRun fresh(N, 55, L);
  const AirlAccuracy acc = airl.accuracy(fresh.collect(64), held, fresh.policy, 4096);
  EXPECT_GT(acc.expert, 0.9);
  EXPECT_GT(acc.policy, 0.9);
  std::printf(
      "held-out accuracy: expert %.3f policy %.3f loss %.3f; last step: expert %.3f "
      "policy %.3f loss %.3f\n",
      acc.expert, acc.policy, acc.loss, airl.stats().disc_acc_expert, airl.stats().disc_acc_policy,
      airl.stats().disc_loss);
  // The demonstrator's transitions earn more dense reward than the random policy's.
  std::vector<float> rd(held.size()), logp(held.size());
  std::vector<float> s(held.size()), s2(held.size()), a(held.size());
  std::vector<uint8_t> done(held.size());
  for (int64_t k = 0; k < held.size(); ++k) {
    s[k] = held.obs(k)[0];
    s2[k] = held.next_obs(k)[0];
    a[k] = held.action(k)[0];
    done[k] = held.terminated(k);
  }
  fresh.policy.log_prob(s.data(), a.data(), static_cast<int>(held.size()), logp.data());
  airl.reward(s.data(), s2.data(), done.data(), logp.data(), static_cast<int>(held.size()),
              rd.data());
  double rd_expert = 0;
  for (float r : rd) rd_expert += r;
  rd_expert /= double(rd.size());
  airl.process(fresh.ro, fresh.policy, 0.0);
  EXPECT_GT(rd_expert, 2.0 * airl.stats().dense_reward_mean);
}

// A rollout with a known dense reward: process() with no discriminator steps.
struct MixCase {
  PolicyRun run;
  std::shared_ptr<ExpertBuffer> expert;
  MixCase(int N, uint64_t seed)
      : run(N, seed),
        expert(
            std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(N, seed + 1), 256))) {}
};

TEST(Airl, ConstantMixingIsTargetPlusWeightedDense) {
  MixCase c(8, 61);
  AirlDef def = small_airl_def(1, 1, 8, 62);
  def.dense_scale = 0.5;
  Airl airl(def, c.expert);
  Rollout& ro = c.run.collect(64);
  airl.process(ro, c.run.policy, 0.3);
  EXPECT_EQ(airl.stats().disc_steps, 4);
  ASSERT_EQ(airl.last_dense().size(), ro.rewards.size());
  double mean = 0;
  for (size_t k = 0; k < ro.rewards.size(); ++k) {
    const float w = static_cast<float>(1.0 - 0.3);
    EXPECT_EQ(ro.rewards[k], w * airl.last_dense()[k] + ro.env_rewards[k]);
    EXPECT_GE(airl.last_dense()[k], 0.0f);  // softplus
    mean += airl.last_dense()[k];
  }
  EXPECT_NEAR(airl.stats().dense_reward_mean, mean / ro.rewards.size(), 1e-6);
  // dense_scale multiplies R_d and nothing else: the same run at scale 1 trains the same
  // discriminator and gives exactly twice the dense reward.
  AirlDef one = def;
  one.dense_scale = 1.0;
  Airl airl1(one, c.expert);
  airl1.process(ro, c.run.policy, 0.3);
  EXPECT_EQ(airl1.discriminator().params(), airl.discriminator().params());
  for (size_t k = 0; k < ro.rewards.size(); ++k)
    ASSERT_EQ(airl.last_dense()[k], 0.5f * airl1.last_dense()[k]);
}

TEST(Airl, RandomMixingAddsTheDenseRewardWithProbabilityOneMinusBeta) {
  const int N = 16;
  MixCase c(N, 71);
  AirlDef def = small_airl_def(1, 1, N, 72);
  def.mixer = RewardMix::random;
  Airl airl(def, c.expert);
  const double beta = 0.3;
  int64_t with = 0, total = 0;
  double added = 0, dense = 0;
  for (int it = 0; it < 4; ++it) {
    Rollout& ro = c.run.collect(256);
    airl.process(ro, c.run.policy, beta);
    for (size_t k = 0; k < ro.rewards.size(); ++k) {
      const float d = airl.last_dense()[k];
      ASSERT_GT(d, 0.0f);
      const float diff = ro.rewards[k] - ro.env_rewards[k];
      // Either the whole dense term is added (magnitude not faded) or none of it.
      if (ro.rewards[k] == d + ro.env_rewards[k]) {
        ++with;
      } else {
        ASSERT_EQ(ro.rewards[k], ro.env_rewards[k]);
      }
      added += diff;
      dense += d;
      ++total;
    }
  }
  const double p = double(with) / double(total), sd = std::sqrt(0.7 * 0.3 / double(total));
  EXPECT_NEAR(p, 1.0 - beta, 4 * sd);
  EXPECT_NEAR(added / dense, 1.0 - beta, 0.03);  // E[R - R_f] = (1 - beta) E[R_d]
}

TEST(Airl, AtBetaOneTheDiscriminatorIsFrozenAndTheRewardIsTheTarget) {
  for (const RewardMix mixer : {RewardMix::constant, RewardMix::random}) {
    MixCase c(8, 81);
    AirlDef def = small_airl_def(1, 1, 8, 82);
    def.mixer = mixer;
    Airl airl(def, c.expert);
    airl.process(c.run.collect(32), c.run.policy, 0.5);
    const auto params = airl.discriminator().params();
    Rollout& ro = c.run.collect(32);
    airl.process(ro, c.run.policy, 1.0);
    EXPECT_EQ(airl.discriminator().params(), params) << enum_name(mixer);
    EXPECT_EQ(airl.stats().disc_steps, 0) << enum_name(mixer);
    EXPECT_EQ(ro.rewards, ro.env_rewards) << enum_name(mixer);
  }
}

TEST(Airl, SaveLoadRoundTripIsBitIdentical) {
  const int N = 8;
  PolicyRun run(N, 91);
  auto make_expert = [] {
    return std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(8, 92), 1024));
  };
  AirlDef def = small_airl_def(1, 1, N, 93);
  def.mixer = RewardMix::random;
  Airl a(def, make_expert());
  for (int it = 0; it < 3; ++it) a.process(run.collect(32), run.policy, 0.25);
  const std::vector<uint8_t> bytes = a.save();
  auto b = Airl::load(bytes, make_expert());  // demonstrations re-collected from the same seed
  EXPECT_EQ(b->save(), bytes);
  // Both continue identically: parameters, Adam state, sampling and mixer streams.
  Rollout& ro = run.collect(32);
  Rollout copy = ro;
  a.process(ro, run.policy, 0.25);
  b->process(copy, run.policy, 0.25);
  EXPECT_EQ(a.discriminator().params(), b->discriminator().params());
  EXPECT_EQ(ro.rewards, copy.rewards);
  EXPECT_EQ(a.save(), b->save());
  // Other demonstrations are refused, and so is a damaged state.
  auto other = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(8, 99), 1024));
  EXPECT_THROW(Airl::load(bytes, other), std::runtime_error);
  std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + bytes.size() / 2);
  EXPECT_THROW(Airl::load(cut, make_expert()), std::runtime_error);
  int64_t size = 0;
  EXPECT_EQ(Airl::peek_def(bytes, &size).mixer, RewardMix::random);
  EXPECT_EQ(size, 1024);
}

TEST(Airl, ResultsDoNotDependOnTheThreadCount) {
  AlignedVector<float> params[2];
  for (int threads : {1, 2}) {
    const int N = 8;
    auto env = track_env(N, 101, 16, threads);
    ActorCritic pi(small_policy_def(1, 1, 101), nullptr);
    RolloutCollector col(N, 1, 101);
    env->reset();
    auto expert =
        std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(N, 102, 16, threads), 512));
    Airl airl(small_airl_def(1, 1, N, 103), expert, threads);  // and the discriminator's lanes
    Rollout ro;
    for (int it = 0; it < 3; ++it) {
      col.collect(*env, pi, nullptr, 32, ro);
      airl.process(ro, pi, 0.0);
    }
    params[threads - 1] = airl.discriminator().params();
  }
  EXPECT_EQ(params[0], params[1]);
}

TEST(AirlConfig, OptionsAreValidatedByName) {
  Config c;
  c.set("dense_form", std::string("logit"));
  c.set("batch", 512.0);
  c.set("hidden", std::vector<double>{64, 32});
  const AirlDef d = read_airl_def(c, 3, 2, 4);
  c.reject_unknown("airl");
  EXPECT_EQ(d.dense_form, DenseForm::logit);
  EXPECT_EQ(d.batch, 512);
  EXPECT_EQ(d.hidden, (std::vector<int>{64, 32}));
  EXPECT_EQ(d.steps_per_update, 4);
  EXPECT_EQ(d.mixer, RewardMix::constant);
  auto fails = [](const char* key, Config::Value v) {
    Config bad;
    bad.set(key, v);
    try {
      read_airl_def(bad, 3, 2, 4);
    } catch (const ConfigError& e) {
      return std::string(e.what()).find(key) != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(fails("dense_form", std::string("exp")));
  EXPECT_TRUE(fails("mixer", std::string("sometimes")));
  EXPECT_TRUE(fails("batch", 0.0));
  EXPECT_TRUE(fails("dense_scale", -1.0));
  EXPECT_TRUE(fails("hidden", std::vector<double>{64.5}));
}

TEST(Airl, RejectsMismatchedInputs) {
  MixCase c(8, 111);
  Airl airl(small_airl_def(1, 1, 8, 112), c.expert);
  PolicyRun other(4, 113);
  EXPECT_THROW(airl.process(other.collect(8), other.policy, 0.0), std::invalid_argument);
  EXPECT_THROW(airl.process(c.run.collect(8), c.run.policy, 1.5), ConfigError);
  EXPECT_THROW(Airl(small_airl_def(2, 1, 8, 1), c.expert), std::invalid_argument);
}

}  // namespace
}  // namespace tp

namespace tp {
namespace {

// The same separation on the real tank domain (136-value observations, 3-D actions): the
// scripted demonstrator against a randomly initialised Gaussian policy.
TEST(AirlTank, SeparatesTheDemonstratorFromARandomPolicy) {
  Config dom;
  dom.set("episode_steps", 128.0);
  const int N = 8;
  auto env = std::make_unique<VecEnv>(make_domain("tank", N, dom), 201, 1);
  auto demo_env = std::make_unique<VecEnv>(make_domain("tank", N, dom), 202, 1);
  auto held_env = std::make_unique<VecEnv>(make_domain("tank", N, dom), 203, 1);
  auto expert = std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*demo_env, 4096));
  const ExpertBuffer held = ExpertBuffer::collect(*held_env, 2048);
  ActorCritic pi(small_policy_def(env->obs_dim(), env->act_dim(), 204), nullptr);
  RolloutCollector col(N, env->act_dim(), 205);
  env->reset();
  AirlDef def = small_airl_def(env->obs_dim(), env->act_dim(), N, 206);
  def.hidden = {128, 128};
  def.lr = 1e-3;
  def.batch = 512;
  Airl airl(def, expert);
  Rollout ro;
  for (int it = 0; it < 40; ++it) {
    col.collect(*env, pi, nullptr, 64, ro);
    airl.process(ro, pi, 0.0);
  }
  col.collect(*env, pi, nullptr, 64, ro);  // not trained on
  const AirlAccuracy acc = airl.accuracy(ro, held, pi, 2048);
  std::printf("tank held-out accuracy: expert %.3f policy %.3f loss %.3f\n", acc.expert, acc.policy,
              acc.loss);
  EXPECT_GT(acc.expert, 0.9);
  EXPECT_GT(acc.policy, 0.9);
}

}  // namespace
}  // namespace tp
