// AIRL stabiliser options: label smoothing, input noise, skipped steps, update ratio, gradient
// penalty, the f reward form, R_d normalisation, the ranking AUC and the version-2 state format.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "core/bytes.h"
#include "core/rng.h"
#include "learners/actor_critic.h"
#include "learners/airl.h"
#include "learners/expert_buffer.h"
#include "learners/normalizer.h"
#include "tests/airl/track_domain.h"

namespace tp {
namespace {

std::unique_ptr<VecEnv> track_env(int n, uint64_t seed) {
  return std::make_unique<VecEnv>(std::make_unique<testing::TrackDomain>(n, 16, 0.0), seed, 1);
}

ActorCriticDef small_policy_def(uint64_t seed) {
  ActorCriticDef d;
  d.obs_dim = d.act_dim = 1;
  d.hidden = {16, 16};
  d.seed = seed;
  return d;
}

AirlDef small_airl_def(int n_envs, uint64_t seed) {
  AirlDef d;
  d.obs_dim = d.act_dim = 1;
  d.n_envs = n_envs;
  d.hidden = {32, 32};
  d.lr = 1e-3;
  d.batch = 256;
  d.seed = seed;
  return d;
}

// A policy on the 1-D track task with its own rollout collector.
struct PolicyRun {
  std::unique_ptr<VecEnv> env;
  ActorCritic policy;
  RolloutCollector collector;
  Rollout ro;
  PolicyRun(int n, uint64_t seed)
      : env(track_env(n, seed)), policy(small_policy_def(seed), nullptr), collector(n, 1, seed) {
    env->reset();
  }
  Rollout& collect(int T) {
    collector.collect(*env, policy, nullptr, T, ro);
    return ro;
  }
};

std::shared_ptr<ExpertBuffer> track_expert(uint64_t seed, int64_t n = 1024) {
  return std::make_shared<ExpertBuffer>(ExpertBuffer::collect(*track_env(8, seed), n));
}

TEST(RankingAuc, CountsPairsAndHalfTies) {
  // Pairs (pos, neg): 3 beats 2, 0, 1; 1 beats 0, ties 1, loses to 2: (3 + 1 + 0.5) / 6.
  const double pos[] = {3, 1}, neg[] = {2, 0, 1};
  EXPECT_DOUBLE_EQ(ranking_auc(pos, 2, neg, 3), 4.5 / 6.0);
  EXPECT_DOUBLE_EQ(ranking_auc(neg, 3, pos, 2), 1.5 / 6.0);
  const double same[] = {1, 1};
  EXPECT_DOUBLE_EQ(ranking_auc(same, 2, same, 2), 0.5);
}

TEST(AirlDiscriminator, SmoothedLabelsGradientMatchesFiniteDifferences) {
  AirlDiscriminator<double> d(3, {6, 6}, 0.9);
  d.init(5);
  const int M = 10;
  Rng rng(7);
  std::vector<double> s(M * 3), s2(M * 3), logp(M);
  std::vector<uint8_t> done(M), label(M);
  for (auto& x : s) x = rng.uniform(-1.5, 1.5);
  for (auto& x : s2) x = rng.uniform(-1.5, 1.5);
  for (int j = 0; j < M; ++j) {
    logp[j] = rng.uniform(-3, 0.5);
    done[j] = j % 4 == 1;
    label[j] = j % 2;
  }
  const double ls = 0.1;
  auto loss = [&] {
    d.forward(s.data(), s2.data(), done.data(), logp.data(), M);
    return d.loss_and_grad(done.data(), label.data(), M, -1, -1, ls);
  };
  const double l0 = loss();
  const AlignedVector<double> g = d.grads();
  // Against the soft-label cross-entropy written out.
  double want = 0;
  for (int j = 0; j < M; ++j) {
    const double x = d.logit()[j], y = label[j] ? 1 - ls : ls;
    want += (y * softplus(-x) + (1 - y) * softplus(x)) / (M / 2);
  }
  EXPECT_NEAR(l0, want, 1e-12);
  double diff = 0, norm = 0;
  for (size_t k = 0; k < g.size(); ++k) {
    const double keep = d.params()[k], h = 1e-6;
    d.params()[k] = keep + h;
    const double up = loss();
    d.params()[k] = keep - h;
    const double down = loss();
    d.params()[k] = keep;
    const double fd = (up - down) / (2 * h);
    diff += (fd - g[k]) * (fd - g[k]);
    norm += g[k] * g[k];
  }
  EXPECT_LT(std::sqrt(diff / norm), 1e-6);
}

TEST(Airl, FFormIsTheShapedRewardWithoutLogPi) {
  PolicyRun run(8, 11);
  AirlDef def = small_airl_def(8, 12);
  def.dense_form = DenseForm::f;
  def.dense_scale = 0.5;
  Airl airl(def, track_expert(13));
  Rollout& ro = run.collect(32);
  airl.process(ro, run.policy, 0.0);
  std::vector<float> r(ro.obs.size()), f(ro.obs.size());
  std::vector<float> next(ro.obs.size());
  for (int t = 0; t < ro.T; ++t)
    for (int i = 0; i < ro.N; ++i) next[size_t(t) * ro.N + i] = ro.next_obs(t, i)[0];
  const int n = static_cast<int>(ro.obs.size());
  airl.reward(ro.obs.data(), next.data(), ro.terminated.data(), ro.logp.data(), n, r.data(),
              f.data());
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(r[k], static_cast<float>(0.5 * double(f[k])));
    ASSERT_EQ(airl.last_dense()[k], r[k]);  // what process() mixed in
  }
}

TEST(Airl, RunningNormalisationGivesTheDenseRewardUnitScale) {
  PolicyRun run(8, 21);
  AirlDef def = small_airl_def(8, 22);
  def.dense_norm = DenseNorm::running;
  Airl airl(def, track_expert(23));
  Rollout& ro = run.collect(64);
  airl.process(ro, run.policy, 0.0);
  // One rollout merged into statistics that start at (count 1e-4, mean 0, var 1): the rollout's
  // normalised R_d has mean ~0 and std ~1.
  double m = 0, v = 0;
  for (float x : airl.last_dense()) m += x;
  m /= airl.last_dense().size();
  for (float x : airl.last_dense()) v += (x - m) * (x - m);
  v /= airl.last_dense().size();
  EXPECT_NEAR(m, 0.0, 1e-3);
  EXPECT_NEAR(std::sqrt(v), 1.0, 1e-3);
  EXPECT_GT(airl.stats().dense_raw_mean, 0.0);  // softplus before normalisation
}

TEST(Airl, UpdateEveryAndSkipAboveControlTheSteps) {
  PolicyRun run(8, 31);
  AirlDef def = small_airl_def(8, 32);
  def.update_every = 2;
  Airl airl(def, track_expert(33));
  for (int it = 0; it < 4; ++it) {
    airl.process(run.collect(32), run.policy, 0.0);
    EXPECT_EQ(airl.stats().disc_steps, it % 2 == 0 ? 4 : 0) << "rollout " << it;
  }
  EXPECT_EQ(airl.stats().updates, 8);
  // A threshold every batch clears: nothing is updated, every step is counted as skipped.
  def.update_every = 1;
  def.skip_above = 1e-9;
  Airl frozen(def, track_expert(33));
  const AlignedVector<float> before = frozen.discriminator().params();
  frozen.process(run.collect(32), run.policy, 0.0);
  EXPECT_EQ(frozen.stats().disc_skipped, 4);
  EXPECT_EQ(frozen.stats().updates, 0);
  EXPECT_EQ(frozen.discriminator().params(), before);
  EXPECT_GT(frozen.stats().disc_loss, 0.0);
}

// disc_gflop counts the discriminator's products in one process() call (and logp_rows the
// policy's log-probabilities it asked for), by hand here: obs 1, hidden (32, 32), so a forward
// row of g (or h) costs 2 (1*32 + 32*32 + 32*1) = 2176 FLOPs and a backward row without the
// input gradient 2 * 2176 - 2 * 32 = 4288. A step of M = 256 policy and 256 expert rows runs g
// on 512 rows and h on 1024 (s and s'); the rollout's R_d then runs g on its 8 x 32 = 256
// transitions and h on 512, and the AUC's expert scores on the whole 1024-row buffer (g on
// 1024, h on 2048).
TEST(Airl, CountsTheDiscriminatorsProducts) {
  PolicyRun run(8, 41);
  Airl airl(small_airl_def(8, 42), track_expert(43));
  airl.process(run.collect(32), run.policy, 0.0);
  ASSERT_EQ(airl.stats().disc_steps, 4);
  const double step = 2176.0 * 1536 + 4288.0 * 1536;
  const double scores = 2176.0 * 768, auc = 2176.0 * 3072;
  EXPECT_DOUBLE_EQ(airl.stats().disc_gflop * 1e9, 4 * step + scores + auc);
  // The policy's log-probabilities: 256 expert rows per step and the AUC's 1024.
  EXPECT_EQ(airl.stats().logp_rows, 4 * 256 + 1024);
  // At beta = 1 the discriminator does nothing.
  airl.process(run.collect(32), run.policy, 1.0);
  EXPECT_EQ(airl.stats().disc_gflop, 0.0);
  EXPECT_EQ(airl.stats().logp_rows, 0);
}

// warmup = k: the first k rollouts train the discriminator exactly as without it, but the
// learner's reward is the target reward alone; from rollout k + 1 on R_d is mixed in again.
TEST(Airl, WarmupTrainsTheDiscriminatorAndMixesNoDenseReward) {
  AirlDef def = small_airl_def(8, 35);
  AirlDef warm_def = def;
  warm_def.warmup = 2;
  Airl plain(def, track_expert(36)), warm(warm_def, track_expert(36));
  PolicyRun run(8, 37);
  for (int it = 0; it < 3; ++it) {
    Rollout& ro = run.collect(32);
    Rollout copy = ro;
    plain.process(ro, run.policy, 0.25);
    warm.process(copy, run.policy, 0.25);
    EXPECT_EQ(warm.discriminator().params(), plain.discriminator().params()) << "rollout " << it;
    EXPECT_EQ(warm.stats().dense_reward_mean, plain.stats().dense_reward_mean);
    if (it < 2) {
      EXPECT_EQ(copy.rewards, copy.env_rewards) << "rollout " << it << " mixed R_d in";
      EXPECT_EQ(warm.stats().dense_weight, 0.0);
      EXPECT_NE(ro.rewards, ro.env_rewards);
    } else {
      EXPECT_EQ(copy.rewards, ro.rewards) << "after the warm-up the rewards are the plain ones";
      EXPECT_EQ(warm.stats().dense_weight, 0.75);
    }
  }
  // The count survives a save and load: a resumed run does not warm up again.
  warm_def.warmup = 4;
  Airl w4(warm_def, track_expert(36));
  for (int it = 0; it < 3; ++it) w4.process(run.collect(32), run.policy, 0.25);
  auto back = Airl::load(w4.save(), track_expert(36));
  Rollout& ro = run.collect(32);
  Rollout copy = ro;
  w4.process(ro, run.policy, 0.25);
  back->process(copy, run.policy, 0.25);
  EXPECT_EQ(copy.rewards, copy.env_rewards) << "rollout 4 of a warm-up of 4";
  EXPECT_EQ(ro.rewards, copy.rewards);
  back->process(copy = run.collect(32), run.policy, 0.25);
  EXPECT_NE(copy.rewards, copy.env_rewards) << "rollout 5 mixes R_d in";
}

// Mean logit gap between the sides after training: a penalised (smoother) discriminator, or one
// that sees noisy inputs or soft labels, separates the 1-D task less sharply.
double logit_gap(const AirlDef& def) {
  PolicyRun run(8, 41);
  Airl airl(def, track_expert(42, 2048));
  for (int it = 0; it < 40; ++it) airl.process(run.collect(32), run.policy, 0.0);
  return airl.stats().logit_expert - airl.stats().logit_policy;
}

TEST(Airl, StabilisersShrinkTheLogitGap) {
  const AirlDef plain = small_airl_def(8, 43);
  const double gap = logit_gap(plain);
  AirlDef gp = plain, noise = plain, smooth = plain;
  gp.grad_penalty = 10.0;
  noise.input_noise = 1.0;
  smooth.label_smoothing = 0.2;
  const double g_gp = logit_gap(gp), g_noise = logit_gap(noise), g_smooth = logit_gap(smooth);
  std::printf("logit gap: plain %.3f, grad_penalty 10 %.3f, input_noise 1 %.3f, ls 0.2 %.3f\n",
              gap, g_gp, g_noise, g_smooth);
  EXPECT_GT(gap, 0.5);
  EXPECT_LT(g_gp, gap);
  EXPECT_LT(g_noise, gap);
  EXPECT_LT(g_smooth, gap);
}

TEST(Airl, StabiliserStateRoundTripsAndContinuesIdentically) {
  PolicyRun run(8, 51);
  AirlDef def = small_airl_def(8, 52);
  def.label_smoothing = 0.05;
  def.input_noise = 0.3;
  def.grad_penalty = 1.0;
  def.update_every = 2;
  def.skip_above = 0.99;
  def.dense_norm = DenseNorm::running;
  def.dense_form = DenseForm::f;
  Airl a(def, track_expert(53));
  for (int it = 0; it < 3; ++it) a.process(run.collect(32), run.policy, 0.0);
  const std::vector<uint8_t> bytes = a.save();
  auto b = Airl::load(bytes, track_expert(53));
  EXPECT_EQ(b->save(), bytes);
  const AirlDef& d = b->def();
  EXPECT_EQ(d.label_smoothing, 0.05);
  EXPECT_EQ(d.grad_penalty, 1.0);
  EXPECT_EQ(d.update_every, 2);
  EXPECT_EQ(d.dense_norm, DenseNorm::running);
  EXPECT_EQ(d.dense_form, DenseForm::f);
  for (int it = 0; it < 2; ++it) {
    Rollout& ro = run.collect(32);
    Rollout copy = ro;
    a.process(ro, run.policy, 0.0);
    b->process(copy, run.policy, 0.0);
    EXPECT_EQ(ro.rewards, copy.rewards);
  }
  EXPECT_EQ(a.save(), b->save());
}

// States of versions 1 and 2 (the layouts before the field record) are tests/golden's
// airl_v1.state and airl_v2.state, written by the builds of those layouts; GoldenRuns.OldFormats
// loads and continues them. Here: a newer build's field is refused, and so is an unknown header.
TEST(Airl, UnknownStateFieldsAndHeadersAreRefused) {
  PolicyRun run(8, 61);
  AirlDef def = small_airl_def(8, 62);
  Airl a(def, track_expert(63));
  a.process(run.collect(32), run.policy, 0.0);
  const std::vector<uint8_t> v3 = a.save();
  // A field this build does not know (here: a name changed in place) is an error naming it.
  std::vector<uint8_t> renamed = v3;
  const std::string name = "auc_expert";
  auto at = std::search(renamed.begin(), renamed.end(), name.begin(), name.end());
  ASSERT_NE(at, renamed.end());
  at[5] = 'X';
  try {
    Airl::load(renamed, track_expert(63));
    ADD_FAILURE() << "a state with an unknown field loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("auc_eXpert"), std::string::npos) << e.what();
  }
  std::vector<uint8_t> bad = v3;
  bad[8 + 15] = '9';
  try {
    Airl::load(bad, track_expert(63));
    ADD_FAILURE() << "a version-9 state loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("taskphase-airl-1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("taskphase-airl-3"), std::string::npos) << e.what();
  }
}

TEST(AirlConfig, StabiliserOptionsAreValidatedByName) {
  Config c;
  c.set("dense_form", std::string("f"));
  c.set("dense_norm", std::string("running"));
  c.set("label_smoothing", 0.1);
  c.set("update_every", 3.0);
  const AirlDef d = read_airl_def(c, 3, 2, 4);
  c.reject_unknown("airl");
  EXPECT_EQ(d.dense_form, DenseForm::f);
  EXPECT_EQ(d.dense_norm, DenseNorm::running);
  EXPECT_EQ(d.update_every, 3);
  // Defaults leave the discriminator as it was.
  const AirlDef z = read_airl_def(Config{}, 3, 2, 4);
  EXPECT_EQ(z.label_smoothing, 0.0);
  EXPECT_EQ(z.input_noise, 0.0);
  EXPECT_EQ(z.skip_above, 0.0);
  EXPECT_EQ(z.update_every, 1);
  EXPECT_EQ(z.grad_penalty, 0.0);
  EXPECT_EQ(z.dense_norm, DenseNorm::none);
  EXPECT_EQ(z.dense_form, DenseForm::softplus);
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
  EXPECT_TRUE(fails("label_smoothing", 0.5));
  EXPECT_TRUE(fails("input_noise", -0.1));
  EXPECT_TRUE(fails("skip_above", 1.5));
  EXPECT_TRUE(fails("update_every", 0.0));
  EXPECT_TRUE(fails("grad_penalty", -1.0));
  EXPECT_TRUE(fails("dense_norm", std::string("batch")));
  EXPECT_TRUE(fails("dense_form", std::string("g")));
}

}  // namespace
}  // namespace tp
