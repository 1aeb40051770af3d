// The off-policy core: replay ring and its episode bounds, hindsight relabelling against
// hand-computed goals, DDPG/TD3 gradients and the Q-filter, resume bit-identity, bad input, and
// small learning tasks.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>
#include <vector>

#include "batch/vec_env.h"
#include "core/sealed.h"
#include "learners/ddpg.h"
#include "learners/hindsight.h"
#include "learners/off_policy_agent.h"
#include "learners/replay_buffer.h"
#include "tiny_tasks.h"

namespace tp {
namespace {

using testing::goal_walk_success;
using testing::tiny_env;
using testing::TinyKind;
using testing::TinyTask;

// One instance's episode of T steps: obs (t, 100 + t), action t, reward t, achieved 1000 + t.
void add_episode(ReplayBuffer& b, int instance, int T, float base) {
  for (int t = 0; t < T; ++t) {
    const float o[2] = {base + t, 100.0f + t}, o2[2] = {base + t + 1, 100.0f + t};
    const float a[1] = {float(t)}, ag[1] = {1000.0f + base + t};
    b.add(instance, o, a, float(t), o2, false, ag, t + 1 == T);
  }
}

TEST(ReplayBuffer, EpisodesEnterWholeAndTheRingOverwritesTheOldestFirst) {
  ReplayBuffer b({2, 1, 1, 2, 10});
  add_episode(b, 0, 4, 0);
  EXPECT_EQ(b.size(), 4);
  // A running episode is staged, not sampled.
  const float o[2] = {50, 50}, a[1] = {0}, ag[1] = {0};
  b.add(1, o, a, 0, o, false, ag, false);
  EXPECT_EQ(b.size(), 4);
  EXPECT_EQ(b.staged(1), 1);
  b.discard_staged(1);
  EXPECT_EQ(b.staged(1), 0);
  add_episode(b, 1, 5, 10);
  EXPECT_EQ(b.size(), 9);
  for (int64_t k = 0; k < 9; ++k) {
    const int64_t i = b.index(k);
    const int t = k < 4 ? int(k) : int(k - 4);
    const int T = k < 4 ? 4 : 5;
    EXPECT_EQ(b.left(i), T - 1 - t) << k;
  }
  // Three more steps wrap the ring: the first episode's first two transitions are gone, and what
  // is left of it still sees its whole future.
  add_episode(b, 0, 3, 20);
  EXPECT_EQ(b.size(), 10);
  EXPECT_EQ(b.added(), 12);
  EXPECT_EQ(b.episodes(), 3);
  EXPECT_FLOAT_EQ(b.obs(b.index(0))[0], 2.0f);  // oldest kept: episode 1, t = 2
  EXPECT_EQ(b.left(b.index(0)), 1);
  EXPECT_FLOAT_EQ(b.achieved(b.later(b.index(0), 1))[0], 1003.0f);
  EXPECT_FLOAT_EQ(b.obs(b.index(9))[0], 22.0f);
  EXPECT_EQ(b.left(b.index(9)), 0);
}

TEST(ReplayBuffer, SaveAndLoadKeepEveryTransitionAndTheStagedSteps) {
  ReplayBuffer a({2, 1, 1, 2, 7});
  add_episode(a, 0, 4, 0);
  add_episode(a, 1, 5, 10);  // wraps
  const float o[2] = {7, 7}, act[1] = {0.5f}, ag[1] = {3};
  a.add(0, o, act, 1, o, true, ag, false);
  ByteWriter w;
  a.save(w);
  ReplayBuffer b({2, 1, 1, 2, 7});
  ByteReader r(w.bytes(), "replay");
  b.load(r);
  r.expect_done();
  ByteWriter w2;
  b.save(w2);
  EXPECT_EQ(w.bytes(), w2.bytes());
  EXPECT_EQ(b.size(), 7);
  EXPECT_EQ(b.staged(0), 1);
  for (int64_t k = 0; k < 7; ++k) EXPECT_EQ(a.obs(a.index(k))[0], b.obs(b.index(k))[0]);
  // Other sizes are refused by name.
  ReplayBuffer c({2, 1, 1, 2, 8});
  ByteReader r2(w.bytes(), "replay");
  EXPECT_THROW(c.load(r2), std::runtime_error);
}

TEST(ReplayBuffer, AnEpisodeLongerThanTheCapacityIsRefused) {
  ReplayBuffer b({2, 1, 0, 1, 3});
  const float o[2] = {0, 0}, a[1] = {0};
  for (int t = 0; t < 3; ++t) b.add(0, o, a, 0, o, false, nullptr, false);
  try {
    b.add(0, o, a, 0, o, false, nullptr, false);
    FAIL() << "no error";
  } catch (const std::length_error& e) {
    EXPECT_NE(std::string(e.what()).find("buffer_size"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReplayBuffer({0, 1, 0, 1, 3}), std::invalid_argument);
}

TEST(Hindsight, FutureGoalsComeFromTheSameEpisodeAtOrAfterTheStepAndRewardsFollowThem) {
  ReplayBuffer b({2, 1, 1, 1, 100});
  add_episode(b, 0, 6, 0);   // achieved 1000..1005
  add_episode(b, 0, 4, 50);  // achieved 1050..1053
  // Reward: 1 when achieved and desired goals are equal (exact floats), else 0.
  const GoalRewardFn same = [](int n, const float* ag, const float* g, float* r) {
    for (int j = 0; j < n; ++j) r[j] = ag[j] == g[j] ? 1.0f : 0.0f;
  };
  DdpgBatch batch;
  resize_batch(batch, 4000, 2, 1);
  Rng rng(7);
  sample_transitions(b, 0, 4000, 4, same, rng, batch);
  int relabelled = 0;
  for (int j = 0; j < 4000; ++j) {
    const float x = batch.obs[size_t(j) * 2], g = batch.obs[size_t(j) * 2 + 1];
    EXPECT_EQ(g, batch.next_obs[size_t(j) * 2 + 1]);  // both observations carry the new goal
    const bool second = x >= 50;
    const int t = int(second ? x - 50 : x), T = second ? 4 : 6;
    const float own_goal = 100.0f + t;
    if (g == own_goal) continue;
    ++relabelled;
    // A goal achieved after step t' in [t, T - 1] of the same episode.
    const float first = 1000.0f + (second ? 50 : 0) + t, last = 1000.0f + (second ? 50 : 0) + T - 1;
    EXPECT_GE(g, first) << j;
    EXPECT_LE(g, last) << j;
    // The reward is recomputed: 1 exactly when the goal is the one achieved by this very step.
    EXPECT_EQ(batch.reward[size_t(j)], g == first ? 1.0f : 0.0f) << j;
  }
  // Probability 1 - 1/(1 + 4) = 0.8; binomial sigma over 4000 draws is 0.0063.
  EXPECT_NEAR(relabelled / 4000.0, 0.8, 0.025);
  // Without relabelling the goals stay and the rewards are the goal reward of the stored ones.
  Rng rng2(7);
  sample_transitions(b, 0, 100, 0, same, rng2, batch);
  for (int j = 0; j < 100; ++j) {
    const float x = batch.obs[size_t(j) * 2];
    EXPECT_EQ(batch.obs[size_t(j) * 2 + 1], 100.0f + (x >= 50 ? x - 50 : x));
    EXPECT_EQ(batch.reward[size_t(j)], 0.0f);
  }
}

DdpgBatch random_batch(int B, int demo, int od, int ad, uint64_t seed) {
  DdpgBatch b;
  resize_batch(b, B, od, ad);
  b.demo = demo;
  Rng r(seed);
  for (float& v : b.obs) v = float(r.uniform(-1, 1));
  for (float& v : b.next_obs) v = float(r.uniform(-1, 1));
  for (float& v : b.act) v = float(r.uniform(-0.9, 0.9));
  for (float& v : b.reward) v = float(r.uniform(-1, 0));
  for (size_t j = 0; j < b.terminal.size(); ++j) b.terminal[j] = j % 5 == 0;
  return b;
}

DdpgDef small_def(bool twin) {
  DdpgDef d;
  d.obs_dim = 3;
  d.act_dim = 2;
  d.hidden = {8, 6};
  d.activation = Activation::tanh;  // smooth, so central differences are accurate
  d.twin = twin;
  d.gamma = 0.9;
  d.action_l2 = 0.7;
  d.q_coef = 1.3;
  d.bc_coef = 0.4;
  d.seed = 11;
  return d;
}

// Central differences of f over a sample of the parameters, against the analytical gradient.
void check_gradient(std::vector<float>& params, const std::vector<float>& grad,
                    const std::function<double()>& f, const char* what) {
  ASSERT_EQ(params.size(), grad.size());
  double worst = 0;
  for (size_t i = 0; i < params.size(); i += 3) {
    const float keep = params[i];
    const float h = 1e-2f;
    params[i] = keep + h;
    const double up = f();
    params[i] = keep - h;
    const double down = f();
    params[i] = keep;
    const double num = (up - down) / (2.0 * h);
    const double err = std::abs(num - grad[i]) / std::max(1e-2, std::abs(num) + std::abs(grad[i]));
    worst = std::max(worst, err);
  }
  EXPECT_LT(worst, 2e-2) << what;
}

TEST(Ddpg, CriticAndActorGradientsMatchFiniteDifferences) {
  for (bool twin : {false, true}) {
    Ddpg d(small_def(twin));
    const DdpgBatch b = random_batch(16, 5, 3, 2, 3);
    for (int k = 0; k < (twin ? 2 : 1); ++k) {
      std::vector<float> g;
      d.critic_loss_grad(b, k, &g);
      check_gradient(
          d.critic_params(k), g, [&] { return d.critic_loss_grad(b, k, nullptr); }, "critic");
    }
    std::vector<float> g;
    d.actor_loss_grad(b, &g);
    check_gradient(
        d.actor_params(), g, [&] { return d.actor_loss_grad(b, nullptr); }, "actor");
  }
}

TEST(Ddpg, TheQFilterKeepsTheCloningTermOnlyWhereTheDemonstrationIsValuedHigher) {
  DdpgDef def = small_def(false);
  const DdpgBatch b = random_batch(40, 20, 3, 2, 5);
  def.q_filter = false;
  Ddpg plain(def);
  def.q_filter = true;
  Ddpg filtered(def);  // the same seed: the same networks
  const double all = plain.actor_loss_grad(b, nullptr);
  const double kept = filtered.actor_loss_grad(b, nullptr);
  // By hand: the cloning sum over the demonstration rows the filter drops.
  std::vector<float> pi(size_t(b.B) * 2), q_pi(b.B), q_demo(b.B);
  filtered.act(b.obs.data(), b.B, pi.data());
  filtered.q_value(b.obs.data(), pi.data(), b.B, q_pi.data());
  filtered.q_value(b.obs.data(), b.act.data(), b.B, q_demo.data());
  double dropped = 0;
  int n_dropped = 0;
  for (int j = b.B - b.demo; j < b.B; ++j) {
    if (q_demo[size_t(j)] > q_pi[size_t(j)]) continue;
    ++n_dropped;
    for (int k = 0; k < 2; ++k) {
      const double e = pi[size_t(j) * 2 + k] - b.act[size_t(j) * 2 + k];
      dropped += e * e;
    }
  }
  ASSERT_GT(n_dropped, 0);
  ASSERT_LT(n_dropped, b.demo);  // the case is not trivial either way
  EXPECT_NEAR(all - kept, def.bc_coef * dropped, 1e-5);
}

TEST(Ddpg, TargetsFollowByPolyakSteps) {
  DdpgDef def = small_def(true);
  def.polyak = 0.75;
  def.policy_delay = 2;
  Ddpg d(def);
  const DdpgBatch b = random_batch(16, 0, 3, 2, 9);
  const std::vector<float> t0 = d.actor_target();
  d.update(b);  // critic only: the delay holds the actor and the targets
  EXPECT_EQ(d.actor_target(), t0);
  EXPECT_EQ(d.actor_updates(), 0);
  const std::vector<float> c_t0 = d.critic_target(1);
  d.update(b);
  EXPECT_EQ(d.actor_updates(), 1);
  for (size_t i = 0; i < t0.size(); i += 7)
    EXPECT_FLOAT_EQ(d.actor_target()[i], 0.75f * t0[i] + 0.25f * d.actor_params()[i]);
  for (size_t i = 0; i < c_t0.size(); i += 7)
    EXPECT_FLOAT_EQ(d.critic_target(1)[i], 0.75f * c_t0[i] + 0.25f * d.critic_params(1)[i]);
}

OffPolicyDef td3_on_tiny() {
  OffPolicyDef d = off_policy_defaults("td3");
  d.ddpg.hidden = {32, 32};
  d.batch = 64;
  d.buffer_size = 5000;
  d.start_steps = 64;
  d.seed = 4;
  d.ddpg.seed = 5;
  return d;
}

TEST(OffPolicyAgent, ResumesBitIdenticallyAndThreadsChangeNothing) {
  OffPolicyDef def = td3_on_tiny();
  def.relabel_k = 4;
  def.demo_episodes = 6;
  def.demo_batch = 16;
  def.ddpg.bc_coef = 0.1;
  auto run = [&](int threads, bool resume) {
    auto env = tiny_env(TinyKind::goal_walk, 8, threads);
    auto agent = std::make_unique<OffPolicyAgent>(def, *env);
    for (int k = 0; k < 4; ++k) agent->iterate(64);
    if (resume) {
      const auto ck = agent->checkpoint();
      const auto es = env->save_state();
      agent.reset();
      env = tiny_env(TinyKind::goal_walk, 8, threads);
      env->load_state(es);
      agent = OffPolicyAgent::load(ck, *env);
    }
    for (int k = 0; k < 4; ++k) agent->iterate(64);
    return agent->checkpoint();
  };
  const auto straight = run(1, false);
  EXPECT_EQ(straight, run(1, true));
  EXPECT_EQ(straight, run(2, false));
}

TEST(OffPolicyAgent, BadInputIsRefusedByName) {
  auto env = tiny_env(TinyKind::bandit, 4, 1);
  auto msg = [](const auto& f) {
    try {
      f();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  OffPolicyDef def = td3_on_tiny();
  def.relabel_k = 4;  // the bandit has no goals
  EXPECT_NE(msg([&] { OffPolicyAgent a(def, *env); }).find("relabel_k"), std::string::npos);
  OffPolicyAgent a(td3_on_tiny(), *env);
  EXPECT_NE(msg([&] { a.iterate(6); }).find("multiple"), std::string::npos);
  EXPECT_NE(msg([] { off_policy_defaults("sac"); }).find("ddpg, td3, her"), std::string::npos);
  Config c;
  c.set("demo_batch", 300.0);
  OffPolicyDef d = td3_on_tiny();
  EXPECT_NE(msg([&] { read_off_policy_def(c, d); }).find("demo_batch"), std::string::npos);
  Config c2;
  c2.set("polyak", 1.5);
  EXPECT_NE(msg([&] { read_off_policy_def(c2, d); }).find("polyak"), std::string::npos);
  // A damaged checkpoint is refused, naming what it is.
  std::vector<uint8_t> ck = a.checkpoint();
  ck[ck.size() / 2] ^= 0x40;
  EXPECT_NE(msg([&] { OffPolicyAgent::load(ck, *env); }).find("off-policy checkpoint"),
            std::string::npos);
  // A checkpoint for other sizes is refused with both sizes.
  auto other = tiny_env(TinyKind::reach, 4, 1);
  EXPECT_NE(msg([&] { OffPolicyAgent::load(a.checkpoint(), *other); }).find("this env has"),
            std::string::npos);
}

// Mean reward of the deterministic actor on fresh bandit episodes.
double bandit_reward(OffPolicyAgent& agent) {
  auto env = tiny_env(TinyKind::bandit, 256, 1, 99);
  std::vector<float> a(256 * 2);
  agent.act(env->obs(), 256, nullptr, true, a.data(), nullptr, nullptr);
  env->step(a.data());
  double r = 0;
  for (int i = 0; i < 256; ++i) r += env->reward()[i];
  return r / 256;
}

TEST(OffPolicyAgent, TD3AndDDPGLearnTheLinearBandit) {
  // Reward -|a - W s|^2: the random policy scores about -0.9, the optimum 0.
  for (const char* algo : {"td3", "ddpg"}) {
    OffPolicyDef def = off_policy_defaults(algo);
    def.ddpg.hidden = {64, 64};
    def.batch = 128;
    def.buffer_size = 20000;
    def.start_steps = 256;
    def.seed = 2;
    def.ddpg.seed = 3;
    auto env = tiny_env(TinyKind::bandit, 16, 1);
    OffPolicyAgent agent(def, *env);
    const double before = bandit_reward(agent);
    for (int k = 0; k < 100; ++k) agent.iterate(32);
    const double after = bandit_reward(agent);
    EXPECT_LT(before, -0.1) << algo;
    EXPECT_GT(after, -0.02) << algo << " before " << before;
  }
}

OffPolicyDef her_on_goal_walk(int relabel_k) {
  OffPolicyDef def = off_policy_defaults("ddpg");
  def.ddpg.hidden = {64, 64};
  def.ddpg.gamma = 0.95;
  def.ddpg.target_low = -20;  // rewards -1 / 0
  def.ddpg.target_high = 0;
  def.batch = 128;
  def.buffer_size = 50000;
  def.relabel_k = relabel_k;
  def.noise = 0.2;
  def.random_eps = 0.2;
  def.updates_per_step = 0.25;
  def.seed = 6;
  def.ddpg.seed = 7;
  return def;
}

TEST(OffPolicyAgent, HindsightRelabellingLearnsASparseGoalTask) {
  // 1-D goals anywhere in [-1, 1], reward only within 0.1: relabelled goals teach the reach.
  // Measured with these seeds: 0.94 after 20 iterations, 1.00 from 40 on (0.00 before training).
  auto env = tiny_env(TinyKind::goal_walk, 8, 1);
  OffPolicyAgent agent(her_on_goal_walk(4), *env);
  EXPECT_LT(goal_walk_success(agent), 0.2);
  for (int k = 0; k < 40; ++k) agent.iterate(8 * 40);
  EXPECT_GE(goal_walk_success(agent), 0.9);
}

TEST(OffPolicyAgent, DemonstrationResetsStartEpisodesFromDemonstrationStates) {
  OffPolicyDef def = td3_on_tiny();
  def.relabel_k = 4;
  def.demo_episodes = 6;
  def.demo_batch = 16;
  def.demo_resets = 1.0;
  auto env = tiny_env(TinyKind::goal_walk, 4, 1);
  OffPolicyAgent agent(def, *env);
  int64_t starts = 0, ended = 0, matched = 0;
  for (int k = 0; k < 6 * 40; ++k) {
    const OffPolicyStats st = agent.iterate(4);
    starts += st.demo_starts;
    ended += int64_t(st.episodes.size());
    for (const auto& e : st.episodes) {
      // With probability 1 the instance goes on from a state of a stored demonstration: its
      // observation is one of theirs, and its step count is that state's (39 - left).
      const ReplayBuffer& demo = *agent.demo_buffer();
      const float* o = env->obs() + 2 * e.instance;
      bool found = false;
      for (int64_t j = 0; j < demo.size() && !found; ++j) {
        const int64_t r = demo.index(j);
        found = demo.obs(r)[0] == o[0] && demo.obs(r)[1] == o[1] &&
                39 - demo.left(r) == env->episode_step(e.instance);
      }
      matched += found;
    }
  }
  EXPECT_EQ(starts, ended);
  EXPECT_EQ(matched, ended);
  // Going on from a uniform step of a 40-step demonstration, an episode leaves the agent fewer
  // than 40 steps (its length, counted from the demonstration's start, stays 40): more episodes
  // end in 240 steps per instance than the 4 x 6 of fresh resets.
  EXPECT_GT(ended, 4 * 6 + 8);
  // The demonstration states are part of the checkpoint: a resumed agent goes on identically.
  const auto ck = agent.checkpoint();
  const auto es = env->save_state();
  agent.iterate(4 * 40);
  const auto after = agent.checkpoint();
  auto env2 = tiny_env(TinyKind::goal_walk, 4, 1);
  env2->load_state(es);
  auto resumed = OffPolicyAgent::load(ck, *env2);
  resumed->iterate(4 * 40);
  EXPECT_EQ(after, resumed->checkpoint());
  // Bad input: resets need demonstrations to start from.
  Config c;
  c.set("demo_resets", 0.5);
  OffPolicyDef none = td3_on_tiny();
  try {
    read_off_policy_def(c, none);
    ADD_FAILURE() << "demo_resets without demo_episodes was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("demo_resets"), std::string::npos);
  }
}

}  // namespace
}  // namespace tp
