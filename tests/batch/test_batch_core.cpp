// Tests of the batched core: thread pool, auto-reset, determinism, control and reward mixers,
// rollouts.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <numeric>

#include "batch/control_mixer.h"
#include "batch/reward_mixer.h"
#include "batch/rollout.h"
#include "batch/thread_pool.h"
#include "batch/vec_env.h"
#include "tests/batch/walk_domain.h"

namespace tp {
namespace {

using testing::WalkDomain;

std::unique_ptr<VecEnv> walk_env(int n, int threads, int limit = 20, uint64_t seed = 7) {
  return std::make_unique<VecEnv>(std::make_unique<WalkDomain>(n, limit), seed, threads);
}

// A linear-Gaussian policy: mean = -k * x, log-std fixed; deterministic per row.
struct LinearPolicy : BatchPolicy {
  float k = 0.5f, log_std = -0.5f;
  int obs_dim() const override { return 2; }
  int act_dim() const override { return 1; }
  void act(const float* obs, int n, const float* noise, bool det, float* a, float* logp,
           float* v) override {
    const float std = std::exp(log_std);
    for (int i = 0; i < n; ++i) {
      const float mean = -k * obs[2 * i];
      const float z = det ? 0.f : noise[i];
      a[i] = mean + std * z;
      logp[i] = -0.5f * z * z - log_std - 0.9189385f;
      v[i] = -std::fabs(obs[2 * i]);
    }
  }
  void value(const float* obs, int n, float* v) override {
    for (int i = 0; i < n; ++i) v[i] = -std::fabs(obs[2 * i]);
  }
};

TEST(ThreadPool, CoversRangeOnceWithAlignment) {
  ThreadPool pool(3);
  std::vector<std::atomic<int>> hits(1001);
  std::vector<std::pair<int, int>> seen(3, {-1, -1});
  pool.parallel_for(1001, 4, [&](int w, int b, int e) {
    seen[w] = {b, e};
    for (int i = b; i < e; ++i) hits[i]++;
  });
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
  for (auto& [b, e] : seen) {
    if (b < 0) continue;
    EXPECT_EQ(b % 4, 0);
    EXPECT_TRUE(e % 4 == 0 || e == 1001);
  }
}

// A grain keeps small ranges on the calling thread and caps the number of ranges at n / grain.
TEST(ThreadPool, RangesHoldAtLeastTheGrain) {
  ThreadPool pool(3);
  auto ranges = [&](int n, int grain) {
    std::vector<std::pair<int, int>> seen(3, {-1, -1});
    std::atomic<int> covered{0};
    pool.parallel_for(
        n, 1,
        [&](int w, int b, int e) {
          seen[w] = {b, e};
          covered += e - b;
        },
        grain);
    EXPECT_EQ(covered.load(), n);
    int used = 0;
    for (auto& [b, e] : seen) {
      if (b < 0 || b == e) continue;
      ++used;
      EXPECT_GE(e - b, grain) << "n " << n << " grain " << grain;
    }
    return used;
  };
  EXPECT_EQ(ranges(255, 128), 1);  // below 2 grains: one range, on the caller
  EXPECT_EQ(ranges(256, 128), 2);
  EXPECT_EQ(ranges(1000, 128), 3);
  EXPECT_EQ(ranges(16, 1), 3);  // the default grain splits as before
}

TEST(ThreadPool, RethrowsWorkerExceptions) {
  ThreadPool pool(2);
  EXPECT_THROW(pool.parallel_for(10, 1,
                                 [](int, int b, int) {
                                   if (b > 0) throw std::runtime_error("boom");
                                 }),
               std::runtime_error);
  // The pool stays usable after an exception.
  std::atomic<int> sum{0};
  pool.parallel_for(10, 1, [&](int, int b, int e) { sum += e - b; });
  EXPECT_EQ(sum.load(), 10);
}

TEST(ThreadPool, RejectsBadThreadCount) {
  EXPECT_THROW(ThreadPool(0), std::invalid_argument);
}

TEST(VecEnv, AutoResetKeepsFinalObservationAndCountsEpisodes) {
  auto env = walk_env(4, 1, /*limit=*/5);
  std::vector<float> act(4, 0.0f);
  for (int t = 0; t < 4; ++t) env->step(act.data());
  const auto early = env->take_episodes();
  for (const auto& r : early) EXPECT_TRUE(r.terminated);  // only a terminal can end one early
  env->step(act.data());  // step 5: every instance that did not terminate truncates
  for (int i = 0; i < 4; ++i) {
    if (!env->terminated()[i]) {
      EXPECT_TRUE(env->truncated()[i]);
      // final_obs carries t/limit == 1 of the finished episode; obs is the new episode's first.
      EXPECT_FLOAT_EQ(env->final_obs()[2 * i + 1], 1.0f);
      EXPECT_FLOAT_EQ(env->obs()[2 * i + 1], 0.0f);
      EXPECT_EQ(env->episode_index(i), 1);
    }
  }
}

TEST(VecEnv, EpisodeRecordsCarryReturnLengthAndInfo) {
  auto env = walk_env(3, 2, 6);
  std::vector<float> act(3, 0.0f);
  double ret[3] = {0, 0, 0};
  std::vector<EpisodeRecord> all;
  for (int t = 0; t < 6; ++t) {
    env->step(act.data());
    for (int i = 0; i < 3; ++i) ret[i] += env->reward()[i];
    for (auto& r : env->take_episodes()) all.push_back(r);
  }
  ASSERT_GE(all.size(), 3u);
  for (auto& r : all) {
    if (r.length == 6) EXPECT_NEAR(r.ret, ret[r.instance], 1e-9);
    ASSERT_EQ(r.info.size(), 1u);
  }
}

// Instance i's stream depends only on (seed, i): N and thread count do not matter.
TEST(VecEnv, DeterministicAcrossThreadsAndBatchSize) {
  auto run = [](int n, int threads, int instance) {
    auto env = walk_env(n, threads, 7, 99);
    std::vector<float> out;
    std::vector<float> act(n);
    for (int t = 0; t < 40; ++t) {
      for (int i = 0; i < n; ++i) act[i] = std::sin(0.3f * t + 0.0f);  // same for every instance
      env->step(act.data());
      out.push_back(env->obs()[2 * instance]);
      out.push_back(env->reward()[instance]);
    }
    return out;
  };
  const auto ref = run(64, 1, 5);
  EXPECT_EQ(ref, run(64, 2, 5));
  EXPECT_EQ(ref, run(64, 4, 5));
  // Instance 5 of 64 equals instance 5 of 6 (same seed, same index).
  EXPECT_EQ(ref, run(6, 3, 5));
}

TEST(VecEnv, ResetByIdsAndBadIds) {
  auto env = walk_env(4, 1);
  env->reset({1, 3}, {11, 12});
  EXPECT_THROW(env->reset({4}, {1}), std::out_of_range);
  EXPECT_THROW(env->reset({1, 2}, {1}), std::invalid_argument);
}

TEST(ControlMixer, RandomStepGivesAgentTheStatedShare) {
  WalkDomain d(200, 1000);
  ControlMixerDef def;
  def.beta = 0.3;
  ControlMixer mixer(d.spec(), 200, 5, def);
  std::vector<int64_t> steps(200, 0);
  std::vector<uint8_t> mask(200);
  double agent = 0;
  const int T = 500;
  for (int t = 0; t < T; ++t) {
    mixer.choose(steps.data(), mask.data());
    for (auto m : mask) agent += m;
  }
  const double share = agent / (200.0 * T);
  EXPECT_NEAR(share, 0.3, 4.0 * std::sqrt(0.3 * 0.7 / (200.0 * T)));
}

TEST(ControlMixer, RandomBlockHoldsControlForBlocks) {
  WalkDomain d(100, 1000);
  ControlMixerDef def;
  def.variant = MixerVariant::random_block;
  def.block = 4;
  def.beta = 0.6;
  ControlMixer mixer(d.spec(), 100, 5, def);
  std::vector<int64_t> steps(100);
  std::vector<uint8_t> mask(100), first(100);
  double agent = 0, total = 0;
  for (int t = 0; t < 400; ++t) {
    std::fill(steps.begin(), steps.end(), t);
    mixer.choose(steps.data(), mask.data());
    if (t % 4 == 0) first = mask;
    EXPECT_EQ(mask, first) << "control changed inside a block at t=" << t;
    for (auto m : mask) agent += m;
    total += 100;
  }
  EXPECT_NEAR(agent / total, 0.6, 4.0 * std::sqrt(0.6 * 0.4 / (100.0 * 100)));
}

TEST(ControlMixer, FixedStepPaperAndPrefixRules) {
  WalkDomain d(1, 100);  // T = 100
  ControlMixerDef def;
  def.variant = MixerVariant::fixed_step;
  def.beta = 0.2;  // period P = 20: demonstrator at t = 0, 20, 40, ...
  ControlMixer paper(d.spec(), 1, 1, def);
  int demo = 0;
  for (int64_t t = 0; t < 100; ++t) {
    uint8_t m;
    paper.choose(&t, &m);
    if (m == 0) ++demo;
    EXPECT_EQ(m == 0, t % 20 == 0) << "t=" << t;
  }
  EXPECT_EQ(demo, 5);
  def.fixed_rule = FixedRule::prefix;
  ControlMixer prefix(d.spec(), 1, 1, def);
  for (int64_t t = 0; t < 100; ++t) {
    uint8_t m;
    prefix.choose(&t, &m);
    EXPECT_EQ(m, t < 20 ? 1 : 0);
  }
}

TEST(ControlMixer, InjectionRateAndBehaviourLogProb) {
  WalkDomain d(1000, 100);
  ControlMixerDef def;
  def.beta = 0.0;
  ControlMixer mixer(d.spec(), 1000, 3, def);
  std::vector<uint8_t> mask(1000, 0);
  std::vector<float> act(1000), logp(1000);
  int random = 0, total = 0;
  for (int rep = 0; rep < 20; ++rep) {
    std::fill(act.begin(), act.end(), 0.25f);
    mixer.behave(mask.data(), act.data(), logp.data());
    for (int i = 0; i < 1000; ++i) {
      ++total;
      if (logp[i] == static_cast<float>(std::log(0.5))) {
        ++random;
        EXPECT_GE(act[i], -1.f);
        EXPECT_LE(act[i], 1.f);
      } else {
        EXPECT_FLOAT_EQ(logp[i], static_cast<float>(std::log(0.8)));
        EXPECT_EQ(act[i], 0.25f);
      }
    }
  }
  EXPECT_NEAR(random / double(total), 0.2, 0.02);
}

TEST(ControlMixer, RejectsBadDefinitions) {
  WalkDomain d(1, 10);
  ControlMixerDef def;
  def.beta = 1.5;
  EXPECT_THROW(ControlMixer(d.spec(), 1, 1, def), ConfigError);
  def.beta = 0.5;
  def.block = 0;
  EXPECT_THROW(ControlMixer(d.spec(), 1, 1, def), ConfigError);
  Config c;
  c.set("mixer", std::string("sometimes"));
  EXPECT_THROW(read_control_mixer_def(c, ControlMixerDef{}), ConfigError);
}

TEST(RewardMixer, ConstantAndRandomHaveTheStatedExpectation) {
  const int T = 2000, N = 50;
  std::vector<float> dense(T * N, 2.0f), target(T * N, 1.0f), out(T * N);
  RewardMixer constant(N, 1, "constant");
  constant.mix(T, 0.25, dense.data(), target.data(), out.data());
  for (float r : out) EXPECT_FLOAT_EQ(r, 0.75f * 2.0f + 1.0f);
  RewardMixer random(N, 1, "random");
  random.mix(T, 0.25, dense.data(), target.data(), out.data());
  const double mean = std::accumulate(out.begin(), out.end(), 0.0) / out.size();
  // E = (1 - beta)(R_d + R_f) + beta R_f = 2.5, per-sample sd = 2 * sqrt(0.25 * 0.75).
  EXPECT_NEAR(mean, 2.5, 4 * 2 * std::sqrt(0.1875 / out.size()));
  EXPECT_THROW(RewardMixer(N, 1, "often"), ConfigError);
}

TEST(Rollout, CollectsMixedControlWithBehaviourLogProbs) {
  auto env = walk_env(8, 2, 10);
  LinearPolicy policy;
  ControlMixerDef def;
  def.beta = 0.5;
  ControlMixer mixer(env->spec(), 8, 11, def);
  RolloutCollector collector(8, 1, 13);
  Rollout ro;
  collector.collect(*env, policy, &mixer, 25, ro);
  ASSERT_EQ(ro.T, 25);
  EXPECT_GT(ro.demo_share(), 0.3);
  EXPECT_LT(ro.demo_share(), 0.7);
  for (int k = 0; k < 25 * 8; ++k) {
    if (ro.demo[k]) {
      EXPECT_TRUE(std::fabs(ro.logp[k] - std::log(0.8f)) < 1e-6 ||
                  std::fabs(ro.logp[k] - std::log(0.5f)) < 1e-6);
    }
  }
  // Every truncation at t = 9, 19 has a bootstrap value V(final obs) = -|x_final|.
  for (int t = 0; t < 25; ++t)
    for (int i = 0; i < 8; ++i) {
      const size_t k = size_t(t) * 8 + i;
      if (ro.truncated[k]) {
        ASSERT_GE(ro.final_row[k], 0);
        EXPECT_FLOAT_EQ(ro.final_values[k], -std::fabs(ro.final_obs[size_t(ro.final_row[k]) * 2]));
        EXPECT_FLOAT_EQ(ro.next_obs(t, i)[1], 1.0f);
      }
    }
  EXPECT_EQ(ro.env_steps, 200);
}

TEST(Rollout, SameSeedsSameRolloutWhateverTheThreads) {
  auto collect = [](int threads) {
    auto env = walk_env(16, threads, 10);
    LinearPolicy policy;
    ControlMixerDef def;
    def.beta = 0.4;
    ControlMixer mixer(env->spec(), 16, 11, def);
    RolloutCollector collector(16, 1, 13);
    Rollout ro;
    collector.collect(*env, policy, &mixer, 30, ro);
    return std::make_pair(ro.actions, ro.env_rewards);
  };
  EXPECT_EQ(collect(1), collect(2));
  EXPECT_EQ(collect(1), collect(3));
}

TEST(Rollout, CheckpointedCollectorAndEnvContinueBitIdentically) {
  LinearPolicy policy;
  ControlMixerDef def;
  def.beta = 0.5;
  auto env_a = walk_env(6, 2, 10);
  ControlMixer mix_a(env_a->spec(), 6, 21, def);
  RolloutCollector a(6, 1, 3);
  Rollout ra, rb;
  a.collect(*env_a, policy, &mix_a, 7, ra);
  // Snapshot everything, continue A, then restore into fresh objects B and continue B.
  const auto env_state = env_a->save_state();
  const auto col_state = a.save_state();
  const auto mix_state = mix_a.save_state();
  a.collect(*env_a, policy, &mix_a, 13, ra);

  auto env_b = walk_env(6, 1, 10, /*seed=*/12345);
  ControlMixer mix_b(env_b->spec(), 6, 999, def);
  RolloutCollector b(6, 1, 999);
  env_b->load_state(env_state);
  b.load_state(col_state);
  mix_b.load_state(mix_state);
  b.collect(*env_b, policy, &mix_b, 13, rb);
  EXPECT_EQ(ra.obs, rb.obs);
  EXPECT_EQ(ra.actions, rb.actions);
  EXPECT_EQ(ra.logp, rb.logp);
  EXPECT_EQ(ra.env_rewards, rb.env_rewards);
  EXPECT_EQ(ra.demo, rb.demo);

  const std::vector<uint8_t> bad = {1, 2, 3};
  EXPECT_THROW(b.load_state(bad), std::runtime_error);
  EXPECT_THROW(env_b->load_state(bad), std::runtime_error);
  auto small = walk_env(3, 1, 10);
  EXPECT_THROW(small->load_state(env_state), std::runtime_error);
}

}  // namespace
}  // namespace tp
