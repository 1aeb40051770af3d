// RND on PPO: the fixed target, the predictor's learning, the normalisers and the non-episodic
// intrinsic returns by hand, RND off unchanged, checkpoints, threads, options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "learners/agent.h"
#include "learners/ppo.h"
#include "learners/rnd.h"
#include "tiny_tasks.h"

namespace tp {
namespace {

using testing::TinyKind;
using testing::TinyTask;

Config ppo_config(bool rnd, const std::string& topology = "shared") {
  Config c;
  c.set("hidden", std::vector<double>{32, 32});
  c.set("topology", topology);
  c.set("lr", 1e-3);
  c.set("epochs", 3.0);
  c.set("minibatch", 128.0);
  c.set("seed", 5.0);
  if (rnd) {
    c.set("rnd.init_steps", 16.0);
    c.set("rnd.lr", 1e-3);
  }
  return c;
}

struct Trainer {
  std::unique_ptr<VecEnv> env;
  std::unique_ptr<Agent> agent;
  Trainer(const Config& c, int threads, int n = 16) {
    env = std::make_unique<VecEnv>(std::make_unique<TinyTask>(TinyKind::far_reach, n), 11, threads);
    const PpoDef d = read_ppo_def(c, env->obs_dim(), env->act_dim());
    c.reject_unknown("test ppo");
    agent = std::make_unique<Agent>(d, *env);
  }
  IterationStats iterate(int64_t steps = 512) {
    IterateDef d;
    d.steps = steps;
    return agent->iterate(d);
  }
};

// A rollout of T x N given observations (no episode ends), s_T = last.
Rollout rollout_of(int T, int N, int od, const std::vector<float>& obs,
                   const std::vector<float>& last) {
  Rollout ro;
  ro.resize(T, N, od, 1);
  ro.obs = obs;
  ro.last_obs = last;
  std::fill(ro.terminated.begin(), ro.terminated.end(), 0);
  std::fill(ro.truncated.begin(), ro.truncated.end(), 0);
  return ro;
}

RndDef small_rnd(int od, int n) {
  RndDef d;
  d.on = true;
  d.obs_dim = od;
  d.n_envs = n;
  d.seed = 99;
  d.lr = 1e-3;
  d.proportion = 1.0;
  return d;
}

TEST(Rnd, TargetNeverChangesWhilePredictorAndPolicyTrain) {
  Trainer r(ppo_config(true), 2);
  const auto target = r.agent->ppo().rnd()->target_params();
  const auto predictor = r.agent->ppo().rnd()->predictor_params();
  for (int it = 0; it < 3; ++it) r.iterate();
  EXPECT_EQ(r.agent->ppo().rnd()->target_params(), target);
  EXPECT_NE(r.agent->ppo().rnd()->predictor_params(), predictor);
  // Different draws for the two networks: an equal start would give no reward at all.
  EXPECT_NE(target, predictor);
}

// The predictor learns what it is shown: its loss on one set of observations falls, and
// observations it never saw then get a larger intrinsic reward than those it did.
TEST(Rnd, PredictorLossFallsAndNovelObservationsEarnMore) {
  const int T = 64, N = 4, od = 2, B = T * N;
  Rnd rnd(small_rnd(od, N));
  // Seen: a cluster around (-1, -1); novel: around (+1, +1). Both inside the statistics, which
  // are seeded from the union (as random steps would cover both).
  Rng g(7);
  std::vector<float> seen(size_t(B) * od), novel(size_t(B) * od), both;
  for (auto& x : seen) x = float(-1.0 + 0.2 * g.normal());
  for (auto& x : novel) x = float(1.0 + 0.2 * g.normal());
  both = seen;
  both.insert(both.end(), novel.begin(), novel.end());
  rnd.seed_observations(both.data(), 2 * B);
  rnd.mark_seeded();
  const std::vector<float> last(seen.begin(), seen.begin() + N * od);
  const Rollout ro = rollout_of(T, N, od, seen, last);
  std::vector<float> r_int(B);
  std::vector<int> idx(B);
  std::iota(idx.begin(), idx.end(), 0);
  double first = 0, last_loss = 0;
  for (int update = 0; update < 30; ++update) {
    rnd.prepare(ro, r_int.data());
    double share = 0;
    for (int s = 0; s < B; s += 64) {
      const double l = rnd.train_step(idx.data() + s, 64, &share);
      if (update == 0 && s == 0) first = l;
      last_loss = l;
    }
    EXPECT_DOUBLE_EQ(share, 4.0);  // proportion 1: every row of the 4 minibatches
  }
  // Measured with these seeds: 0.50 -> 0.0023 (a factor of 215).
  EXPECT_LT(last_loss, first / 20) << first << " -> " << last_loss;
  std::vector<float> e_seen(B), e_novel(B);
  rnd.errors(seen.data(), B, e_seen.data());
  rnd.errors(novel.data(), B, e_novel.data());
  const double ms = std::accumulate(e_seen.begin(), e_seen.end(), 0.0) / B;
  const double mn = std::accumulate(e_novel.begin(), e_novel.end(), 0.0) / B;
  // Measured: seen 0.0020, novel 0.28 (a factor of 144).
  EXPECT_GT(mn, 20 * ms) << "seen " << ms << ", novel " << mn;
}

TEST(Rnd, ProportionKeepsAboutThatShareOfRows) {
  const int T = 64, N = 8, od = 2, B = T * N;
  RndDef d = small_rnd(od, N);
  d.proportion = 0.25;
  Rnd rnd(d);
  std::vector<float> obs(size_t(B) * od, 0.5f), last(size_t(N) * od, 0.5f), r_int(B);
  rnd.prepare(rollout_of(T, N, od, obs, last), r_int.data());
  std::vector<int> idx(B);
  std::iota(idx.begin(), idx.end(), 0);
  double share = 0;
  for (int s = 0; s < B; s += 128) rnd.train_step(idx.data() + s, 128, &share);
  // 512 Bernoulli(0.25) draws: mean share 0.25 with a standard deviation of 0.019.
  EXPECT_NEAR(share / 4, 0.25, 0.06);
}

// Hand-computed: T = 3, one instance, an episode ends after t = 1. The extrinsic GAE cuts there;
// the intrinsic one runs straight through.
TEST(Rnd, IntrinsicReturnsIgnoreEpisodeEnds) {
  const float r[3] = {1.0f, 0.5f, 2.0f}, v[3] = {0.2f, 0.4f, 0.6f}, last[1] = {0.8f};
  const double g = 0.9, lam = 0.5;
  float adv[3], ret[3];
  intrinsic_gae(3, 1, r, v, last, g, lam, adv, ret);
  // delta_2 = 2 + 0.9*0.8 - 0.6 = 2.12; A_2 = 2.12
  // delta_1 = 0.5 + 0.9*0.6 - 0.4 = 0.64; A_1 = 0.64 + 0.45*2.12 = 1.594
  // delta_0 = 1 + 0.9*0.4 - 0.2 = 1.16;  A_0 = 1.16 + 0.45*1.594 = 1.8773
  EXPECT_NEAR(adv[2], 2.12, 1e-6);
  EXPECT_NEAR(adv[1], 1.594, 1e-6);
  EXPECT_NEAR(adv[0], 1.8773, 1e-6);
  for (int t = 0; t < 3; ++t) EXPECT_NEAR(ret[t], adv[t] + v[t], 1e-6);
}

// The running std of the discounted intrinsic return, by hand: two instances, two steps.
TEST(Rnd, IntrinsicRewardNormalizerByHand) {
  IntrinsicRewardNormalizer n(2, 0.5);
  const float r[4] = {1.0f, 2.0f, 3.0f, 4.0f};  // [t][i]
  float out[4];
  n.apply(2, 2, r, out);
  // Returns: t0 (1, 2); t1 (0.5 + 3, 1 + 4) = (3.5, 5). Batch of 4: mean 2.875,
  // population var ((1.875^2 + 0.875^2 + 0.625^2 + 2.125^2) / 4) = 2.296875. Merged into the
  // prior (count 1e-4, mean 0, var 1): var = (1e-4 + 4 * 2.296875 + 2.875^2 * 4e-4 / 4.0001)
  // / 4.0001.
  const double c = 1e-4, nb = 4, tot = c + nb;
  const double var = (1.0 * c + 2.296875 * nb + 2.875 * 2.875 * c * nb / tot) / tot;
  EXPECT_NEAR(n.var(), var, 1e-12);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(out[k], r[k] / std::sqrt(var + 1e-8), 1e-5);
  ASSERT_EQ(n.returns().size(), 2u);
  EXPECT_DOUBLE_EQ(n.returns()[0], 3.5);
  EXPECT_DOUBLE_EQ(n.returns()[1], 5.0);
  // Never reset: the next rollout continues the returns.
  const float r2[2] = {0.0f, 0.0f};
  float out2[2];
  n.apply(1, 2, r2, out2);
  EXPECT_DOUBLE_EQ(n.returns()[0], 1.75);
}

// RND's observation normaliser: (x - mean) / sqrt(var + 1e-8), clipped at 5, seeded by random
// steps and then merged with each rollout's observations.
TEST(Rnd, ObservationNormalizerByHand) {
  const int N = 1, od = 1;
  RndDef d = small_rnd(od, N);
  Rnd rnd(d);
  const float seedrows[4] = {1.0f, 2.0f, 3.0f, 4.0f};
  rnd.seed_observations(seedrows, 4);
  // mean 2.5, var 1.25 merged with the prior (1e-4, 0, 1).
  const double c = 1e-4, tot = c + 4;
  const double mean = 2.5 * 4 / tot;
  const double var = (1.0 * c + 1.25 * 4 + 2.5 * 2.5 * c * 4 / tot) / tot;
  const RunningMeanStd& s = rnd.obs_normalizer().stats();
  EXPECT_NEAR(s.mean()[0], mean, 1e-12);
  EXPECT_NEAR(s.var()[0], var, 1e-12);
  const float x[3] = {3.0f, 100.0f, -100.0f};
  float y[3];
  rnd.obs_normalizer().normalize(x, 3, y);
  EXPECT_NEAR(y[0], (3.0 - mean) / std::sqrt(var + 1e-8), 1e-5);
  EXPECT_EQ(y[1], 5.0f);
  EXPECT_EQ(y[2], -5.0f);
}

// The step's reward is the error on the observation it led to: the true final one at an
// episode end, s_{t+1} otherwise, s_T at the rollout's end.
TEST(Rnd, RewardIsTheErrorOnTheNextObservation) {
  const int T = 2, N = 1, od = 1;
  RndDef d = small_rnd(od, N);
  Rnd rnd(d);
  Rollout ro = rollout_of(T, N, od, {0.1f, 0.2f}, {0.3f});
  ro.terminated[0] = 1;
  ro.final_row[0] = 0;
  ro.final_obs = {-0.7f};
  std::vector<float> raw(2), r_int(2);
  const float next[2] = {-0.7f, 0.3f};
  rnd.errors(next, 2, raw.data());  // the statistics are unchanged until prepare() merges
  rnd.prepare(ro, r_int.data());
  const double scale = r_int[0] / raw[0];
  EXPECT_GT(scale, 0.0);
  EXPECT_NEAR(r_int[1] / raw[1], scale, 1e-5 * scale);
  EXPECT_NEAR(rnd.stats().int_error_mean, (raw[0] + raw[1]) / 2.0, 1e-7);
}

// Without `rnd` nothing changes: the network is the one PPO always had (its layout and initial
// parameters are the first blocks of an RND network's), no intrinsic statistics are reported and
// the checkpoint carries no RND state. (tests/golden pins PPO's training against outputs stored
// by earlier builds.)
TEST(Rnd, OffLeavesPpoAsItWas) {
  for (const char* topo : {"shared", "separate"}) {
    Config off = ppo_config(false, topo), on = ppo_config(true, topo);
    Config falsy = ppo_config(false, topo);
    falsy.set("rnd", false);
    const PpoDef d_off = read_ppo_def(off, 2, 1), d_on = read_ppo_def(on, 2, 1);
    const PpoDef d_false = read_ppo_def(falsy, 2, 1);
    EXPECT_FALSE(d_off.rnd.on);
    EXPECT_FALSE(d_false.rnd.on);
    EXPECT_TRUE(d_on.rnd.on);
    const Ppo a(d_off, 4, nullptr), b(d_on, 4, nullptr), f(d_false, 4, nullptr);
    EXPECT_EQ(a.save(), f.save()) << topo;
    const auto la = a.policy().layout(), lb = b.policy().layout();
    ASSERT_EQ(lb.size(), la.size() + (std::string(topo) == "shared" ? 2u : 6u));
    for (size_t k = 0; k + 1 < la.size(); ++k) {
      EXPECT_EQ(la[k].name, lb[k].name);
      EXPECT_EQ(la[k].offset, lb[k].offset);
      const auto pa = a.policy().params().begin() + la[k].offset;
      const auto pb = b.policy().params().begin() + lb[k].offset;
      EXPECT_TRUE(std::equal(pa, pa + la[k].size, pb)) << la[k].name;
    }
    EXPECT_EQ(la.back().name, "log_std");
    std::map<std::string, std::vector<uint8_t>> extras;
    Ppo::load(a.save(), nullptr, &extras);
    EXPECT_TRUE(extras.empty());
    Ppo::load(b.save(), nullptr, &extras);
    EXPECT_TRUE(extras.empty()) << "RND's state is PPO's own, not the caller's extra";
  }
  Trainer r(ppo_config(false), 2);
  const IterationStats s = r.iterate();
  EXPECT_FALSE(s.update.rnd_on);
  bool named = false;
  for_each_scalar(s, [&](const char* k, auto) { named |= std::string(k).rfind("int_", 0) == 0; });
  EXPECT_FALSE(named);
}

TEST(Rnd, StatisticsOfAnIteration) {
  Trainer r(ppo_config(true), 2);
  const IterationStats s = r.iterate();
  ASSERT_TRUE(s.update.rnd_on);
  EXPECT_EQ(s.update.rnd.rnd_init_steps, 16 * 16);
  EXPECT_GT(s.update.rnd.int_reward_mean, 0.0);
  EXPECT_GT(s.update.rnd.int_reward_std, 0.0);
  EXPECT_GT(s.update.rnd.predictor_loss, 0.0);
  EXPECT_GT(s.update.rnd.int_value_loss, 0.0);
  EXPECT_NEAR(s.update.rnd.predictor_share, 0.25, 0.1);
  EXPECT_EQ(s.env_steps, 512);  // the seeding steps are not the rollout's
  std::map<std::string, double> named;
  for_each_scalar(s, [&](const char* k, auto v) { named[k] = double(v); });
  for (const char* k : {"int_reward_mean", "int_reward_std", "predictor_loss", "int_value_loss",
                        "int_explained_variance", "int_return_std", "rnd_init_steps"})
    EXPECT_EQ(named.count(k), 1u) << k;
  EXPECT_EQ(r.iterate().update.rnd.rnd_init_steps, 0);  // seeded once
}

TEST(Rnd, CheckpointRoundTripContinuesBitIdentically) {
  for (const char* topo : {"shared", "separate"}) {
    Trainer a(ppo_config(true, topo), 2);
    a.iterate();
    a.iterate();
    const auto ckpt = a.agent->checkpoint();
    const auto env_state = a.env->save_state();
    a.iterate();
    const IterationStats sa = a.iterate();

    Trainer b(ppo_config(true, topo), 2);
    b.env->load_state(env_state);
    b.agent = Agent::load(ckpt, *b.env);
    ASSERT_NE(b.agent->ppo().rnd(), nullptr);
    EXPECT_TRUE(b.agent->ppo().rnd()->seeded());
    b.iterate();
    const IterationStats sb = b.iterate();
    EXPECT_EQ(sb.update.rnd.rnd_init_steps, 0);
    EXPECT_EQ(sa.update.total_loss, sb.update.total_loss) << topo;
    EXPECT_EQ(sa.update.rnd.predictor_loss, sb.update.rnd.predictor_loss) << topo;
    EXPECT_EQ(a.agent->policy().params(), b.agent->policy().params()) << topo;
    EXPECT_EQ(a.agent->ppo().rnd()->predictor_params(), b.agent->ppo().rnd()->predictor_params());
    EXPECT_EQ(a.agent->checkpoint(), b.agent->checkpoint()) << topo;
  }
  // A damaged RND state is refused with an error, not misread.
  Trainer a(ppo_config(true), 1);
  a.iterate();
  std::vector<uint8_t> bad = a.agent->ppo().rnd()->save();
  bad.resize(bad.size() / 2);
  EXPECT_THROW(Rnd::load(bad), std::runtime_error);
}

TEST(Rnd, SameResultsWithOneAndTwoThreads) {
  for (const char* topo : {"shared", "separate"}) {
    Trainer a(ppo_config(true, topo), 1), b(ppo_config(true, topo), 2);
    for (int it = 0; it < 3; ++it) {
      const IterationStats sa = a.iterate(), sb = b.iterate();
      EXPECT_EQ(sa.update.total_loss, sb.update.total_loss) << topo;
      EXPECT_EQ(sa.update.rnd.int_reward_mean, sb.update.rnd.int_reward_mean) << topo;
    }
    EXPECT_EQ(a.agent->policy().params(), b.agent->policy().params()) << topo;
    EXPECT_EQ(a.agent->ppo().rnd()->predictor_params(), b.agent->ppo().rnd()->predictor_params());
  }
}

std::string error_of(const Config& c) {
  try {
    const PpoDef d = read_ppo_def(c, 2, 1);
    c.reject_unknown("taskphase.ppo");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Rnd, BadOptionsAreNamedWithTheirRanges) {
  Config c;
  c.set("rnd.proportion", 1.5);
  EXPECT_NE(error_of(c).find("proportion"), std::string::npos) << error_of(c);
  EXPECT_NE(error_of(c).find("[0.001, 1]"), std::string::npos) << error_of(c);
  Config g;
  g.set("rnd.int_gamma", -0.1);
  EXPECT_NE(error_of(g).find("int_gamma"), std::string::npos) << error_of(g);
  Config u;
  u.set("rnd.int_coeff", 1.0);
  const std::string eu = error_of(u);
  EXPECT_NE(eu.find("int_coeff"), std::string::npos) << eu;
  EXPECT_NE(eu.find("int_coef"), std::string::npos) << eu;  // the known keys are listed
  Config h;
  h.set("rnd.hidden", std::vector<double>{32.5});
  EXPECT_NE(error_of(h).find("rnd.hidden"), std::string::npos) << error_of(h);
  Config f;
  f.set("rnd", false);
  f.set("rnd.features", 8.0);
  EXPECT_NE(error_of(f).find("'rnd' is false"), std::string::npos) << error_of(f);
  Config t;
  t.set("rnd", true);
  EXPECT_EQ(error_of(t), "");
}

}  // namespace
}  // namespace tp
