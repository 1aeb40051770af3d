// Tests of the pendulum domain: Gymnasium's formulas by hand, reset distribution, time limit,
// determinism through VecEnv, bad input, snapshots and the swing-up demonstrator's return.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "batch/evaluate.h"
#include "batch/vec_env.h"
#include "core/bytes.h"
#include "core/rng.h"
#include "engine/pendulum/pendulum_domain.h"
#include "engine/registry.h"

namespace tp::pendulum {
namespace {

constexpr double kPi = std::numbers::pi;

std::unique_ptr<PendulumDomain> make(int n, const Config& cfg = {}) {
  auto d = make_domain("pendulum", n, cfg);
  return std::unique_ptr<PendulumDomain>(static_cast<PendulumDomain*>(d.release()));
}

// A snapshot in the domain's layout (magic "PND1", th, thdot, return, steps, max_steps), so tests
// can put an instance in any state.
std::vector<uint8_t> state_bytes(double th, double thdot, int32_t steps = 0,
                                 int32_t max_steps = 200, double ret = 0.0) {
  ByteWriter w;
  w.put<uint32_t>(0x31444E50);
  w.put<double>(th);
  w.put<double>(thdot);
  w.put<double>(ret);
  w.put<int32_t>(steps);
  w.put<int32_t>(max_steps);
  return w.take();
}

struct Bufs {
  std::vector<float> act, obs, rew;
  std::vector<uint8_t> term, trunc;
  explicit Bufs(int n) : act(n, 0.0f), obs(3 * n), rew(n), term(n), trunc(n) {}
  void step(Domain& d, int b, int e) {
    d.step(b, e, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
  }
};

// Pendulum-v1's step as written in Gymnasium, kept apart from the domain's code: the expected
// values below come from here or from literal arithmetic.
struct Reference {
  double th, thdot;
  static double normalize(double x) {
    const double y = x + kPi;
    return y - 2 * kPi * std::floor(y / (2 * kPi)) - kPi;
  }
  double step(double a, double g = 10.0) {
    const double u = std::clamp(a, -2.0, 2.0);
    const double n = normalize(th);
    const double cost = n * n + 0.1 * thdot * thdot + 0.001 * u * u;
    double v = thdot + (3 * g / 2 * std::sin(th) + 3.0 * u) * 0.05;
    v = std::clamp(v, -8.0, 8.0);
    th = th + v * 0.05;
    thdot = v;
    return -cost;
  }
};

TEST(Pendulum, SpecIsPendulumV1) {
  auto d = make(2);
  const DomainSpec& s = d->spec();
  EXPECT_EQ(s.name, "pendulum");
  EXPECT_EQ(s.observation.shape, std::vector<int>{3});
  EXPECT_EQ(s.observation.low, (std::vector<float>{-1, -1, -8}));
  EXPECT_EQ(s.observation.high, (std::vector<float>{1, 1, 8}));
  EXPECT_EQ(s.action.shape, std::vector<int>{1});
  EXPECT_EQ(s.action.low, std::vector<float>{-2});
  EXPECT_EQ(s.action.high, std::vector<float>{2});
  EXPECT_EQ(s.max_episode_steps, 200);
  EXPECT_EQ(s.idle_action, std::vector<float>{0});
  EXPECT_EQ(s.goal_dim, 0);
  ASSERT_FALSE(s.episode_keys.empty());
  EXPECT_EQ(s.episode_keys[0], "score");
  EXPECT_EQ(d->param_names(), std::vector<std::string>{"max_steps"});
  const auto names = domain_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "pendulum"), names.end());
}

TEST(Pendulum, AngleNormalizeIsNumpysFlooredModulo) {
  EXPECT_EQ(angle_normalize(0.0), 0.0);
  EXPECT_DOUBLE_EQ(angle_normalize(1.0), 1.0);
  EXPECT_DOUBLE_EQ(angle_normalize(-1.0), -1.0);
  // Above pi the angle wraps to the negative side, below -pi to the positive one.
  EXPECT_NEAR(angle_normalize(3.5), 3.5 - 2 * kPi, 1e-15);
  EXPECT_NEAR(angle_normalize(-3.5), -3.5 + 2 * kPi, 1e-15);
  EXPECT_NEAR(angle_normalize(10.0), 10.0 - 4 * kPi, 1e-14);
  EXPECT_NEAR(angle_normalize(-100.0), -100.0 + 32 * kPi, 1e-13);
  // (pi + pi) % 2pi is 0 in NumPy, so pi maps to -pi; -pi stays.
  EXPECT_EQ(angle_normalize(kPi), -kPi);
  EXPECT_EQ(angle_normalize(-kPi), -kPi);
  for (double x = -50.0; x < 50.0; x += 0.37) {
    const double y = angle_normalize(x);
    EXPECT_GE(y, -kPi);
    EXPECT_LT(y, kPi);
    EXPECT_NEAR(y, Reference::normalize(x), 1e-12) << x;
  }
}

// Reward from the state before the update, then the velocity, its clip and the angle.
TEST(Pendulum, OneStepByHand) {
  auto d = make(1);
  Bufs b(1);
  d->set_state(0, state_bytes(1.0, 0.5));
  b.act[0] = 1.5f;
  b.step(*d, 0, 1);
  const double cost = 1.0 * 1.0 + 0.1 * 0.25 + 0.001 * 2.25;
  EXPECT_FLOAT_EQ(b.rew[0], static_cast<float>(-cost));
  const double v = 0.5 + (15.0 * std::sin(1.0) + 3.0 * 1.5) * 0.05;
  EXPECT_NEAR(d->theta_dot(0), v, 1e-15);
  EXPECT_NEAR(d->theta(0), 1.0 + v * 0.05, 1e-15);
  EXPECT_FLOAT_EQ(b.obs[0], static_cast<float>(std::cos(1.0 + v * 0.05)));
  EXPECT_FLOAT_EQ(b.obs[1], static_cast<float>(std::sin(1.0 + v * 0.05)));
  EXPECT_FLOAT_EQ(b.obs[2], static_cast<float>(v));
  EXPECT_EQ(b.term[0], 0);
  EXPECT_EQ(b.trunc[0], 0);
  EXPECT_EQ(d->steps(0), 1);
}

TEST(Pendulum, ActionIsClippedToTwoInCostAndDynamics) {
  for (const float a : {5.0f, -3.0f, std::numeric_limits<float>::infinity(),
                        -std::numeric_limits<float>::infinity()}) {
    const double u = a > 0 ? 2.0 : -2.0;
    auto d = make(1);
    Bufs b(1);
    d->set_state(0, state_bytes(0.3, -0.2));
    b.act[0] = a;
    b.step(*d, 0, 1);
    EXPECT_FLOAT_EQ(b.rew[0], static_cast<float>(-(0.09 + 0.1 * 0.04 + 0.001 * 4.0))) << a;
    const double v = -0.2 + (15.0 * std::sin(0.3) + 3.0 * u) * 0.05;
    EXPECT_NEAR(d->theta_dot(0), v, 1e-15) << a;
    EXPECT_NEAR(d->theta(0), 0.3 + v * 0.05, 1e-15) << a;
  }
}

TEST(Pendulum, SpeedIsClippedAtEightBeforeTheAngleMoves) {
  auto d = make(2);
  Bufs b(2);
  // 7.5 + (15 sin 1.5 + 6) 0.05 = 8.548... -> 8, and symmetrically -> -8.
  d->set_state(0, state_bytes(1.5, 7.5));
  d->set_state(1, state_bytes(-1.5, -7.5));
  b.act = {2.0f, -2.0f};
  b.step(*d, 0, 2);
  EXPECT_EQ(d->theta_dot(0), 8.0);
  EXPECT_EQ(d->theta_dot(1), -8.0);
  EXPECT_NEAR(d->theta(0), 1.5 + 8.0 * 0.05, 1e-15);
  EXPECT_NEAR(d->theta(1), -1.5 - 8.0 * 0.05, 1e-15);
  EXPECT_FLOAT_EQ(b.obs[2], 8.0f);
  EXPECT_FLOAT_EQ(b.obs[5], -8.0f);
  // The cost saw the unclipped, pre-step speed.
  EXPECT_FLOAT_EQ(b.rew[0], static_cast<float>(-(1.5 * 1.5 + 0.1 * 56.25 + 0.004)));
}

TEST(Pendulum, CostNormalizesAnAngleAbovePiButTheStateStaysUnwrapped) {
  auto d = make(1);
  Bufs b(1);
  const double th = 10.0;  // 10 - 4 pi = -2.566...
  d->set_state(0, state_bytes(th, 0.0));
  b.act[0] = 0.0f;
  b.step(*d, 0, 1);
  const double n = th - 4 * kPi;
  EXPECT_FLOAT_EQ(b.rew[0], static_cast<float>(-(n * n)));
  const double v = 15.0 * std::sin(th) * 0.05;
  EXPECT_NEAR(d->theta(0), th + v * 0.05, 1e-14);  // Gymnasium never wraps th
  EXPECT_FLOAT_EQ(b.obs[0], static_cast<float>(std::cos(th + v * 0.05)));
}

TEST(Pendulum, TrajectoryFollowsTheReference) {
  auto d = make(1);
  Bufs b(1);
  Reference ref{2.9, -0.7};
  d->set_state(0, state_bytes(ref.th, ref.thdot));
  const float actions[] = {0.3f, -1.2f, 2.5f, -7.0f, 0.0f, 1.99f, -2.0f, 0.5f};
  for (int k = 0; k < 40; ++k) {
    const float a = actions[k % 8];
    b.act[0] = a;
    b.step(*d, 0, 1);
    const double r = ref.step(a);
    EXPECT_FLOAT_EQ(b.rew[0], static_cast<float>(r)) << k;
    EXPECT_NEAR(d->theta(0), ref.th, 1e-9) << k;
    EXPECT_NEAR(d->theta_dot(0), ref.thdot, 1e-9) << k;
  }
}

TEST(Pendulum, GravityIsAnOption) {
  Config cfg;
  cfg.set("g", 9.81);
  auto d = make(1, cfg);
  Bufs b(1);
  Reference ref{0.8, 0.1};
  d->set_state(0, state_bytes(ref.th, ref.thdot));
  b.act[0] = -0.4f;
  b.step(*d, 0, 1);
  EXPECT_FLOAT_EQ(b.rew[0], static_cast<float>(ref.step(static_cast<double>(-0.4f), 9.81)));
  EXPECT_NEAR(d->theta_dot(0), ref.thdot, 1e-15);
}

TEST(Pendulum, ResetDrawsThetaThenSpeedFromTheSeed) {
  auto d = make(4);
  std::vector<float> obs(12);
  double lo_th = 1, hi_th = -1, lo_v = 1, hi_v = -1, mean_th = 0;
  const int draws = 4000;
  for (int s = 0; s < draws; ++s) {
    const uint64_t seed = derive_seed(77, s);
    d->reset(2, seed, obs.data());
    Rng rng(seed);
    const double th = rng.uniform(-kPi, kPi);
    const double v = rng.uniform(-1.0, 1.0);
    ASSERT_EQ(d->theta(2), th);
    ASSERT_EQ(d->theta_dot(2), v);
    ASSERT_EQ(obs[6], static_cast<float>(std::cos(th)));
    ASSERT_EQ(obs[7], static_cast<float>(std::sin(th)));
    ASSERT_EQ(obs[8], static_cast<float>(v));
    ASSERT_EQ(d->steps(2), 0);
    lo_th = std::min(lo_th, th), hi_th = std::max(hi_th, th), mean_th += th / draws;
    lo_v = std::min(lo_v, v), hi_v = std::max(hi_v, v);
  }
  EXPECT_GE(lo_th, -kPi);
  EXPECT_LT(hi_th, kPi);
  EXPECT_LT(lo_th, -3.1);
  EXPECT_GT(hi_th, 3.1);
  EXPECT_GE(lo_v, -1.0);
  EXPECT_LT(hi_v, 1.0);
  EXPECT_LT(lo_v, -0.99);
  EXPECT_GT(hi_v, 0.99);
  EXPECT_NEAR(mean_th, 0.0, 0.1);  // sd of the mean: pi/sqrt(3 * 4000) = 0.029
}

// The TimeLimit(200) of gymnasium.make: truncated at step 200, never terminated.
TEST(Pendulum, TimeLimitTruncatesAtStepTwoHundred) {
  VecEnv env(make(3), 5, 1);
  std::vector<float> act(3, 0.7f);
  for (int t = 1; t <= 400; ++t) {
    env.step(act.data());
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(env.terminated()[i], 0) << t;
      ASSERT_EQ(env.truncated()[i], t % 200 == 0 ? 1 : 0) << t;
    }
  }
  const auto eps = env.take_episodes();
  ASSERT_EQ(eps.size(), 6u);
  for (const auto& e : eps) {
    EXPECT_EQ(e.length, 200);
    EXPECT_FALSE(e.terminated);
    EXPECT_EQ(e.info[0], e.ret);  // score is the return, to the bit
    EXPECT_EQ(e.info[1], 200);
    EXPECT_LT(e.ret, 0.0);
  }
}

TEST(Pendulum, MaxStepsFromConfigAndPerInstance) {
  Config cfg;
  cfg.set("max_steps", 50.0);
  auto d = make(2, cfg);
  EXPECT_EQ(d->spec().max_episode_steps, 50);
  d->set_param(1, "max_steps", 10);
  EXPECT_EQ(d->get_param(0, "max_steps"), 50);
  EXPECT_EQ(d->get_param(1, "max_steps"), 10);
  VecEnv env(std::move(d), 1, 1);
  std::vector<float> act(2, 0.0f);
  for (int t = 1; t <= 50; ++t) {
    env.step(act.data());
    EXPECT_EQ(env.truncated()[0], t == 50 ? 1 : 0) << t;
    EXPECT_EQ(env.truncated()[1], t % 10 == 0 ? 1 : 0) << t;
  }
}

// Instance i's trajectory depends only on its seeds and actions: one instance or 64, one range
// or several on threads, one VecEnv thread or three.
TEST(Pendulum, DeterministicForAnyBatchSizeAndRangeSplit) {
  const int n = 64, steps = 450;  // past two auto-resets
  auto actions = [](VecEnv& env, int t, std::vector<float>& act) {
    env.demonstrate(act.data());
    for (int i = 0; i < env.size(); ++i) {
      // Every third step a per-instance pseudo-random torque, out of the box half the time.
      if ((t + i) % 3 == 0) act[i] = static_cast<float>(Rng::stream(9, i, t).uniform(-4, 4));
    }
  };
  std::vector<std::vector<float>> obs;
  std::vector<std::vector<double>> returns;
  for (int threads : {1, 3}) {
    VecEnv env(make(n), 21, threads);
    std::vector<float> act(n);
    for (int t = 0; t < steps; ++t) {
      actions(env, t, act);
      env.step(act.data());
    }
    obs.emplace_back(env.obs(), env.obs() + 3 * n);
    std::vector<double> r;
    for (const auto& e : env.take_episodes()) r.push_back(e.ret);
    returns.push_back(r);
  }
  ASSERT_EQ(obs[0].size(), obs[1].size());
  EXPECT_EQ(0, std::memcmp(obs[0].data(), obs[1].data(), obs[0].size() * sizeof(float)));
  EXPECT_EQ(returns[0], returns[1]);
  ASSERT_EQ(returns[0].size(), 128u);

  // Instance 0 alone (same seed, so the same streams) against instance 0 of the batch.
  VecEnv one(make(1), 21, 1);
  std::vector<float> act(1);
  for (int t = 0; t < steps; ++t) {
    actions(one, t, act);
    one.step(act.data());
  }
  EXPECT_EQ(0, std::memcmp(one.obs(), obs[0].data(), 3 * sizeof(float)));

  // Instance 37 of a 64-batch stepped in two ranges on two threads against a lone instance with
  // the same reset seed and actions.
  auto big = make(n);
  auto lone = make(1);
  Bufs bb(n), b1(1);
  for (int i = 0; i < n; ++i) big->reset(i, derive_seed(4, i), bb.obs.data());
  lone->reset(0, derive_seed(4, 37), b1.obs.data());
  for (int t = 0; t < 150; ++t) {
    auto work = [&](int b, int e) {
      big->demonstrate(b, e, bb.act.data());
      if (t % 4 == 0)
        for (int i = b; i < e; ++i) bb.act[i] = 0.25f * static_cast<float>(i % 7) - 0.75f;
      bb.step(*big, b, e);
    };
    std::thread th(work, 13, n);
    work(0, 13);
    th.join();
    lone->demonstrate(0, 1, b1.act.data());
    if (t % 4 == 0) b1.act[0] = 0.25f * static_cast<float>(37 % 7) - 0.75f;
    b1.step(*lone, 0, 1);
    ASSERT_EQ(0, std::memcmp(&bb.obs[3 * 37], b1.obs.data(), 3 * sizeof(float))) << t;
    ASSERT_EQ(bb.rew[37], b1.rew[0]) << t;
  }
}

TEST(Pendulum, UnknownAndOutOfRangeConfigAreRejectedByName) {
  auto error_of = [](const Config& cfg) -> std::string {
    try {
      make_domain("pendulum", 1, cfg);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  };
  auto contains = [](const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
  };
  Config typo;
  typo.set("gravity", 9.81);
  std::string e = error_of(typo);
  EXPECT_TRUE(contains(e, "unknown config key 'gravity' for domain 'pendulum'")) << e;
  EXPECT_TRUE(contains(e, "known keys: g, max_steps")) << e;
  for (const double g : {-1.0, 101.0, std::nan("")}) {
    Config c;
    c.set("g", g);
    e = error_of(c);
    EXPECT_TRUE(contains(e, "config key 'g'") && contains(e, "allowed [0, 100]")) << e;
  }
  Config text;
  text.set("g", std::string("strong"));
  EXPECT_TRUE(contains(error_of(text), "'g' must be a number")) << error_of(text);
  for (const double m : {0.0, 100001.0, 2.5}) {
    Config c;
    c.set("max_steps", m);
    e = error_of(c);
    EXPECT_TRUE(contains(e, "config key 'max_steps'") && contains(e, "[1, 1e+05]")) << e;
  }
}

TEST(Pendulum, BadParamsAreRejectedByName) {
  auto d = make(2);
  auto error_of = [&](auto&& f) -> std::string {
    try {
      f();
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_EQ(error_of([&] { d->set_param(0, "episode_steps", 5); }),
            "unknown param 'episode_steps' for domain pendulum; known params: max_steps");
  EXPECT_EQ(error_of([&] { d->get_param(0, "g"); }),
            "unknown param 'g' for domain pendulum; known params: max_steps");
  for (const double v : {0.0, 2.5, 1e6, std::nan("")}) {
    EXPECT_EQ(error_of([&] { d->set_param(1, "max_steps", v); }),
              "param 'max_steps' must be an integer in [1, 100000]")
        << v;
  }
  EXPECT_EQ(d->get_param(1, "max_steps"), 200);
  EXPECT_EQ(error_of([&] { d->set_param(2, "max_steps", 5); }),
            "pendulum: instance 2 out of range [0, 1]");
}

TEST(Pendulum, NonFiniteActionsFollowTheProjectRule) {
  // NaN is 0 (as in the tank and the arm), +-Inf the box edge.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::pair<float, float> cases[] = {{nan, 0.0f}, {-nan, 0.0f}, {inf, 2.0f}, {-inf, -2.0f}};
  for (const auto& [bad, same] : cases) {
    auto d = make(2);
    Bufs b(2);
    d->set_state(0, state_bytes(2.0, 1.0));
    d->set_state(1, state_bytes(2.0, 1.0));
    b.act = {bad, same};
    b.step(*d, 0, 2);
    EXPECT_TRUE(std::isfinite(b.rew[0]));
    EXPECT_EQ(b.rew[0], b.rew[1]) << bad;
    EXPECT_EQ(0, std::memcmp(&b.obs[0], &b.obs[3], 3 * sizeof(float))) << bad;
  }
}

TEST(Pendulum, SnapshotIsExact) {
  auto d = make(3);
  Bufs b(3);
  for (int i = 0; i < 3; ++i) d->reset(i, derive_seed(8, i), b.obs.data());
  for (int t = 0; t < 30; ++t) {
    d->demonstrate(0, 3, b.act.data());
    b.step(*d, 0, 3);
  }
  const auto saved = d->get_state(1);
  EXPECT_EQ(saved.size(), 36u);
  d->set_state(1, saved);
  EXPECT_EQ(d->get_state(1), saved);  // set_state(get_state) is a no-op
  std::vector<float> first;
  for (int t = 0; t < 40; ++t) {
    d->demonstrate(0, 3, b.act.data());
    b.step(*d, 0, 3);
    first.insert(first.end(), &b.obs[3], &b.obs[6]);
  }
  double info_a[3], info_b[3];
  d->episode_info(1, info_a);
  d->set_state(1, saved);
  auto other = make(1);  // a snapshot moves between domains too
  other->set_state(0, saved);
  Bufs o(1);
  for (int t = 0; t < 40; ++t) {
    d->demonstrate(0, 3, b.act.data());
    b.step(*d, 0, 3);
    other->demonstrate(0, 1, o.act.data());
    o.step(*other, 0, 1);
    ASSERT_EQ(0, std::memcmp(&first[3 * t], &b.obs[3], 3 * sizeof(float))) << t;
    ASSERT_EQ(0, std::memcmp(&first[3 * t], o.obs.data(), 3 * sizeof(float))) << t;
  }
  d->episode_info(1, info_b);
  EXPECT_EQ(0, std::memcmp(info_a, info_b, sizeof info_a));
  EXPECT_EQ(d->steps(1), 70);

  // Through the whole-batch checkpoint of VecEnv.
  VecEnv env(make(4), 3, 2);
  std::vector<float> act(4, 1.0f);
  for (int t = 0; t < 250; ++t) env.step(act.data());
  env.take_episodes();  // finished episodes are the caller's, not part of the state
  const auto blob = env.save_state();
  VecEnv again(make(4), 99, 1);
  again.load_state(blob);
  for (int t = 0; t < 150; ++t) {
    env.step(act.data());
    again.step(act.data());
  }
  EXPECT_EQ(0, std::memcmp(env.obs(), again.obs(), 12 * sizeof(float)));
  const auto a = env.take_episodes(), b2 = again.take_episodes();
  ASSERT_EQ(a.size(), 4u);  // the episodes ending at step 400
  ASSERT_EQ(b2.size(), 4u);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(a[k].ret, b2[k].ret);
}

TEST(Pendulum, MalformedSnapshotsAreRefusedAndChangeNothing) {
  auto d = make(1);
  d->set_state(0, state_bytes(1.25, -0.5, 17, 200, -42.0));
  const auto good = d->get_state(0);
  auto error_of = [&](const std::vector<uint8_t>& bytes) -> std::string {
    try {
      d->set_state(0, bytes);
    } catch (const ConfigError& e) {
      EXPECT_EQ(d->get_state(0), good) << "a refused snapshot changed the instance";
      return e.what();
    }
    return "no error";
  };
  EXPECT_EQ(error_of({}), "pendulum snapshot has 0 bytes; expected 36");
  std::vector<uint8_t> cut(good.begin(), good.end() - 1);
  EXPECT_EQ(error_of(cut), "pendulum snapshot has 35 bytes; expected 36");
  std::vector<uint8_t> longer = good;
  longer.push_back(0);
  EXPECT_EQ(error_of(longer), "pendulum snapshot has 37 bytes; expected 36");
  std::vector<uint8_t> foreign = good;
  foreign[0] ^= 0xFF;
  EXPECT_EQ(error_of(foreign), "not a pendulum snapshot");
  const std::string invalid = "pendulum snapshot holds invalid episode data";
  EXPECT_EQ(error_of(state_bytes(std::nan(""), 0.0)), invalid);
  EXPECT_EQ(error_of(state_bytes(std::numeric_limits<double>::infinity(), 0.0)), invalid);
  EXPECT_EQ(error_of(state_bytes(0.0, 8.5)), invalid);
  EXPECT_EQ(error_of(state_bytes(0.0, std::nan(""))), invalid);
  EXPECT_EQ(error_of(state_bytes(0.0, 0.0, -1)), invalid);
  EXPECT_EQ(error_of(state_bytes(0.0, 0.0, 0, 0)), invalid);
  EXPECT_EQ(error_of(state_bytes(0.0, 0.0, 0, 100001)), invalid);
  EXPECT_EQ(error_of(state_bytes(0.0, 0.0, 0, 200, std::nan(""))), invalid);
  EXPECT_EQ(d->theta(0), 1.25);
  EXPECT_EQ(d->steps(0), 17);
}

// The swing-up script on Gymnasium's start distribution: 100 episodes of a fixed batch seed,
// through the project's evaluation (VecEnv, the built-in demonstrator policy).
TEST(Pendulum, DemonstratorSwingsUpAndHolds) {
  const DomainMaker domain = [](int n) { return make_domain("pendulum", n, Config{}); };
  EvaluateDef def;
  def.episodes = 100;
  def.seed = 2024;
  def.threads = 2;
  const Evaluation demo = evaluate(domain, def, BuiltinPolicy::demonstrator);
  ASSERT_EQ(demo.episodes.size(), 100u);
  double mean = 0.0, worst = 0.0;
  int upright = 0;
  for (const auto& e : demo.episodes) {
    EXPECT_EQ(e.length, 200);
    EXPECT_EQ(e.info[0], e.ret);
    mean += e.ret / 100.0;
    worst = std::min(worst, e.ret);
    if (e.info[2] < 0.05) ++upright;
  }
  // Measured: -163.67 (seed 2024; -150.0 on 1000 episodes of the same seed), worst episode
  // -370.4, 100 of 100 end within 0.05 rad of the top. The margin is for another libm's sin and
  // cos, which move a chaotic swing-up's few long episodes. rl-baselines3-zoo's trained agents
  // score -152 (TD3, DDPG) to -172 (PPO).
  EXPECT_GT(mean, -175.0) << "mean " << mean;
  EXPECT_LT(mean, -120.0) << "mean " << mean << ": better than the optimum, so the cost is wrong";
  EXPECT_GE(upright, 98);
  const Evaluation idle = evaluate(domain, def, BuiltinPolicy::idle);
  double idle_mean = 0.0;
  for (const auto& e : idle.episodes) idle_mean += e.ret / 100.0;
  EXPECT_LT(idle_mean, -1000.0) << "idle " << idle_mean;  // hanging down costs ~pi^2 a step
  std::printf("pendulum demonstrator: mean return %.2f, worst %.2f, %d/100 upright; idle %.2f\n",
              mean, worst, upright, idle_mean);
}

}  // namespace
}  // namespace tp::pendulum
