// PPO through the batched core: beta = 1 identity, determinism, checkpoints, tiny learning tasks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "core/sealed.h"
#include "learners/bc.h"
#include "learners/ppo.h"
#include "ppo_on_tiny_task.h"
#include "tiny_tasks.h"

namespace tp {
namespace {

using testing::TinyKind;
using testing::TinyTask;

struct Agent : testing::PpoOnTinyTask {
  Agent(TinyKind kind, int n, const Config& c, int threads, double beta = 1.0, uint64_t seed = 7)
      : PpoOnTinyTask(kind, n, c, threads, beta, seed) {}
  PpoStats iterate(int T) {
    collector->collect(*env, ppo->policy(), mixer.get(), T, ro);
    return ppo->update(ro);
  }
};

Config base_config() {
  Config c;
  c.set("hidden", std::vector<double>{32, 32});
  c.set("lr", 1e-3);
  c.set("epochs", 4.0);
  c.set("minibatch", 256.0);
  c.set("seed", 3.0);
  return c;
}

TEST(Ppo, BetaOneReducesToPlainPpoBitForBit) {
  for (const char* topo : {"shared", "separate"}) {
    Config a = base_config(), b = base_config();
    a.set("topology", std::string(topo));
    b.set("topology", std::string(topo));
    a.set("demo_term", std::string("sn_clip"));
    b.set("demo_term", std::string("ppo_clip"));
    Agent sa(TinyKind::reach, 32, a, 2, 1.0), sb(TinyKind::reach, 32, b, 2, 1.0);
    for (int it = 0; it < 3; ++it) {
      sa.iterate(32);
      sb.iterate(32);
      EXPECT_EQ(sa.ro.demo_share(), 0.0);
    }
    EXPECT_EQ(sa.ppo->policy().params(), sb.ppo->policy().params()) << topo;
  }
}

TEST(Ppo, SameParametersWithOneAndTwoThreads) {
  for (const char* topo : {"shared", "separate"}) {
    Config a = base_config(), b = base_config();
    a.set("topology", std::string(topo));
    b.set("topology", std::string(topo));
    Agent s1(TinyKind::reach, 64, a, 1, 0.5), s2(TinyKind::reach, 64, b, 2, 0.5);
    for (int it = 0; it < 3; ++it) {
      const PpoStats p1 = s1.iterate(16), p2 = s2.iterate(16);
      EXPECT_EQ(p1.total_loss, p2.total_loss);
      EXPECT_GT(s1.ro.demo_share(), 0.3);
    }
    EXPECT_EQ(s1.ppo->policy().checksum(), s2.ppo->policy().checksum()) << topo;
    EXPECT_EQ(s1.ppo->policy().params(), s2.ppo->policy().params()) << topo;
  }
}

TEST(Ppo, CheckpointRoundTripContinuesBitIdentically) {
  Config c = base_config();
  c.set("value_clip", true);
  Agent s(TinyKind::reach, 32, c, 2, 0.5);
  s.iterate(32);
  s.iterate(32);
  const auto bytes =
      s.ppo->save({{"collector", s.collector->save_state()}, {"mixer", s.mixer->save_state()}});
  s.collector->collect(*s.env, s.ppo->policy(), s.mixer.get(), 32, s.ro);
  const Rollout third = s.ro;
  s.ppo->update(third);
  s.ppo->update(third);  // a second update on it: Adam moments and the minibatch RNG matter

  std::map<std::string, std::vector<uint8_t>> extras;
  auto loaded = Ppo::load(bytes, &s.env->pool(), &extras);
  EXPECT_EQ(loaded->iteration(), 2);
  ASSERT_EQ(extras.count("collector"), 1u);
  RolloutCollector col2(32, 1, 0);
  col2.load_state(extras["collector"]);
  EXPECT_EQ(col2.save_state(), extras["collector"]);
  loaded->update(third);
  loaded->update(third);
  EXPECT_EQ(loaded->policy().params(), s.ppo->policy().params());
  EXPECT_EQ(loaded->optimizer().m(), s.ppo->optimizer().m());
  EXPECT_EQ(loaded->save(), s.ppo->save());

  // A file round trip gives the same bytes; a corrupt blob is refused with a clear error.
  const std::string path = ::testing::TempDir() + "/ppo_ckpt.bin";
  s.ppo->save_file(path);
  EXPECT_EQ(Ppo::read_file(path), s.ppo->save());
  std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + bytes.size() / 2);
  EXPECT_THROW(Ppo::load(cut, nullptr), std::runtime_error);
}

// init_from: the trained network, its input statistics and reward scale, under the new learner's
// own options with a fresh Adam; another network shape is refused, saying how they differ.
TEST(Ppo, InitFromTakesTheNetworkAndKeepsItsOwnOptions) {
  Agent s(TinyKind::reach, 32, base_config(), 1, 0.5);
  s.iterate(32);
  s.iterate(32);
  Config c = base_config();
  c.set("lr", 0.0);
  c.set("seed", 99.0);
  Ppo fine(read_ppo_def(c, s.ppo->policy().obs_dim(), s.ppo->policy().act_dim()), 8, nullptr);
  ASSERT_NE(fine.policy().params(), s.ppo->policy().params());
  fine.init_from(*s.ppo);
  EXPECT_EQ(fine.policy().params(), s.ppo->policy().params());
  EXPECT_EQ(fine.policy().obs_normalizer().stats().mean(),
            s.ppo->policy().obs_normalizer().stats().mean());
  EXPECT_EQ(fine.reward_normalizer().var(), s.ppo->reward_normalizer().var());
  EXPECT_EQ(fine.def().lr, 0.0);
  EXPECT_EQ(fine.optimizer().steps(), 0);
  EXPECT_GT(s.ppo->optimizer().steps(), 0);

  Config other = base_config();
  other.set("hidden", std::vector<double>{16, 32});
  Ppo small(read_ppo_def(other, s.ppo->policy().obs_dim(), s.ppo->policy().act_dim()), 8, nullptr);
  try {
    small.init_from(*s.ppo);
    FAIL() << "a network of another shape was taken";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("hidden 32,32, shared) is not this learner's"),
              std::string::npos)
        << e.what();
  }
}

// The checkpoint's definition is the field lists' record: every option, set away from its
// default, comes back as it was; a field this build does not know is refused by name.
TEST(Ppo, CheckpointKeepsEveryOptionOfTheFieldLists) {
  Config c = base_config();
  for (auto [k, v] : {std::pair{"gamma", 0.9},
                      {"lam", 0.8},
                      {"adam_eps", 1e-6},
                      {"clip", 0.3},
                      {"ent_coef", 0.01},
                      {"vf_coef", 0.7},
                      {"max_grad_norm", 0.9},
                      {"vf_clip", 0.4},
                      {"reward_clip", 5.0},
                      {"logz_weight", 0.01},
                      {"rho_bar", 0.9},
                      {"target_kl", 0.5},
                      {"critic_warmup", 2.0},
                      {"guide_coef", 0.2},
                      {"guide_decay", 0.5},
                      {"log_std_init", -0.5},
                      {"obs_clip", 5.0}})
    c.set(k, v);
  for (auto [k, v] : {std::pair{"activation", "relu"},
                      {"topology", "separate"},
                      {"value_loss", "clipped_only"},
                      {"demo_term", "truncated"},
                      {"is_norm", "all"},
                      {"demo_likelihood", "clipped"},
                      {"demo_injected", "out"},
                      {"demo_logp", "policy"},
                      {"guide_on", "all"},
                      {"guide_loss", "mse"}})
    c.set(k, std::string(v));
  for (const char* k : {"norm_obs", "norm_reward", "norm_adv", "norm_obs_update"}) c.set(k, false);
  const PpoDef d = read_ppo_def(c, 3, 2);
  c.reject_unknown("test ppo");
  const Ppo ppo(d, 4, nullptr);
  const auto bytes = ppo.save();
  const PpoDef e = Ppo::load(bytes, nullptr)->def();
  // Every option above is away from its default, so a field the record dropped would come back
  // as its default and a fresh Ppo made from the loaded definition would save other bytes.
  EXPECT_EQ(Ppo(e, 4, nullptr).save(), bytes);
  EXPECT_EQ(e.loss.demo, DemoTerm::truncated);
  EXPECT_EQ(e.guide_on, GuideOn::all);
  EXPECT_FALSE(e.net.shared);
  EXPECT_EQ(e.net.seed, d.net.seed);
  // Renaming a stored field makes it one this build does not know (the content is sealed again,
  // as a build that wrote that field would have: the checksum is not what this checks).
  std::vector<uint8_t> renamed = unseal_copy(bytes.data(), bytes.size(), "test checkpoint");
  const std::string name = "guide_decay";
  auto at = std::search(renamed.begin(), renamed.end(), name.begin(), name.end());
  ASSERT_NE(at, renamed.end());
  at[6] = 'X';
  try {
    Ppo::load(seal(renamed), nullptr);
    ADD_FAILURE() << "a checkpoint with an unknown field loaded";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find("guide_Xecay"), std::string::npos) << err.what();
  }
}

TEST(PpoConfig, RejectsUnknownAndOutOfRangeByName) {
  Config c;
  c.set("clip", 50.0);
  try {
    read_ppo_def(c, 2, 1);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("clip"), std::string::npos);
  }
  Config u;
  u.set("learning_rate", 0.1);
  read_ppo_def(u, 2, 1);
  EXPECT_THROW(u.reject_unknown("ppo"), ConfigError);
}

// §10.4: the mean action of a contextual bandit converges to W* s.
TEST(PpoLearning, ContextualBandit) {
  Config c = base_config();
  c.set("gamma", 0.0);
  c.set("lr", 3e-3);
  c.set("topology", std::string("separate"));
  Agent s(TinyKind::bandit, 256, c, 2);
  auto error = [&] {
    Rng rng(99);
    const int n = 512;
    std::vector<float> obs(n * 2), a(n * 2), lp(n), v(n), noise(n * 2, 0.f);
    for (auto& x : obs) x = float(rng.uniform(-1, 1));
    s.ppo->policy().act(obs.data(), n, noise.data(), true, a.data(), lp.data(), v.data());
    double e = 0;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 2; ++k) {
        const double t = TinyTask::kW[k][0] * obs[2 * i] + TinyTask::kW[k][1] * obs[2 * i + 1];
        e += (a[2 * i + k] - t) * (a[2 * i + k] - t);
      }
    return e / n;
  };
  const double before = error();
  for (int it = 0; it < 50; ++it) s.iterate(8);  // 2048 samples per update
  const double after = error();
  EXPECT_GT(before, 0.1);
  EXPECT_LT(after, 0.01);
}

// §10.4: with bootstrapping at truncation V -> 1/(1 - gamma) = 10; treating the truncation as a
// termination instead gives the average finite-horizon return, about 4.14.
double learned_constant_value(bool bootstrap) {
  Config c;
  c.set("hidden", std::vector<double>{16});
  c.set("gamma", 0.9);
  c.set("lam", 1.0);
  c.set("lr", 0.03);
  c.set("epochs", 4.0);
  c.set("minibatch", 128.0);
  c.set("norm_reward", false);
  c.set("topology", std::string("separate"));
  c.set("seed", 5.0);
  Agent s(TinyKind::constant, 16, c, 2);
  for (int it = 0; it < 60; ++it) {
    s.collector->collect(*s.env, s.ppo->policy(), nullptr, 32, s.ro);
    if (!bootstrap) {
      for (size_t k = 0; k < s.ro.truncated.size(); ++k)
        if (s.ro.truncated[k]) s.ro.terminated[k] = 1, s.ro.truncated[k] = 0;
    }
    s.ppo->update(s.ro);
  }
  float one = 1.0f, v = 0;
  s.ppo->policy().value(&one, 1, &v);
  return v;
}

TEST(PpoLearning, TimeLimitBootstrapping) {
  EXPECT_NEAR(learned_constant_value(true), 10.0, 0.6);
  EXPECT_NEAR(learned_constant_value(false), 4.14, 0.4);
}

// §10.4: PPO trained on a stream where a (stochastic, known-density) demonstrator controls half
// the steps learns a deterministic policy that reaches the sparse-reward target by itself. The
// task needs 14 or more full-speed steps towards the goal, which undirected exploration does not
// find; the same budget with the agent alone (beta = 1) and with the demonstrator's steps given no
// policy gradient (demo_term = ignore) runs beside it, so the test says what the demonstrator's
// steps add rather than what PPO on this task can do anyway.
struct ReachResult {
  int before = 0, early = 0, after = 0;  // successes before, after 2 and after 40 updates
  double demo_share = 0;
};

ReachResult reach_after_training(double beta, const char* demo_term) {
  Config c = base_config();
  c.set("gamma", 0.95);
  c.set("ent_coef", 0.0);
  c.set("lr", 1e-3);
  c.set("demo_term", std::string(demo_term));
  Agent s(TinyKind::far_reach, 64, c, 2, beta);
  // Evaluate the mean action with the agent in full control, on 100 fresh episodes.
  auto successes = [&] {
    VecEnv eval(std::make_unique<TinyTask>(TinyKind::far_reach, 100), 1234, 2);
    RolloutCollector col(100, 1, 5);
    Rollout ro;
    col.collect(eval, s.ppo->policy(), nullptr, 40, ro, true);
    int n = 0;
    for (const auto& ep : ro.episodes) n += ep.episode == 0 && ep.info[0] > 0.5;
    return n;
  };
  ReachResult r;
  r.before = successes();
  for (int it = 0; it < 40; ++it) {
    r.demo_share += s.iterate(40).demo_share / 40;
    if (it == 1) r.early = successes();
  }
  r.after = successes();
  return r;
}

// Measured (seed 3): with the demonstrator in half the steps and its importance-sampled term the
// agent alone reaches the goal in 100 of 100 episodes after 2 updates; with those steps given no
// gradient (ignore) 0 after 2 and 100 after 40 (the agent learns only from its own steps in
// episodes the demonstrator carried); alone (beta = 1) 0 after 2 and 43 after 40 (one side only).
TEST(PpoLearning, DemonstratorStepsTeachSparseTask) {
  const ReachResult mixed = reach_after_training(0.5, "sn_clip");
  const ReachResult alone = reach_after_training(1.0, "sn_clip");
  const ReachResult ignored = reach_after_training(0.5, "ignore");
  EXPECT_LT(mixed.before, 20);
  EXPECT_NEAR(mixed.demo_share, 0.5, 0.05);
  EXPECT_NEAR(ignored.demo_share, 0.5, 0.05);
  EXPECT_EQ(alone.demo_share, 0.0);
  EXPECT_GE(mixed.early, 80);
  EXPECT_LT(ignored.early, 20);
  EXPECT_LT(alone.early, 20);
  EXPECT_GE(mixed.after, 80);
  EXPECT_GE(ignored.after, 80);
  EXPECT_LE(alone.after, 60);
}

TEST(BehaviourCloning, LinearDemonstratorFitsBelowTolerance) {
  ActorCriticDef d;
  d.obs_dim = 3;
  d.act_dim = 2;
  d.hidden = {32, 32};
  d.seed = 4;
  ActorCritic pi(d, nullptr);
  BcData data;
  data.obs_dim = 3;
  data.act_dim = 2;
  Rng rng(8);
  for (int e = 0; e < 40; ++e)
    for (int t = 0; t < 100; ++t) {
      float o[3];
      for (float& x : o) x = float(rng.uniform(-1, 1));
      data.obs.insert(data.obs.end(), o, o + 3);
      data.act.push_back(0.5f * o[0] - 0.25f * o[2]);
      data.act.push_back(0.3f * o[1]);
      data.episode.push_back(e);
    }
  BcDef bd;
  bd.epochs = 60;
  bd.patience = 60;
  bd.lr = 3e-3;
  bd.minibatch = 128;
  const BcStats st = behaviour_clone(pi, data, bd);
  EXPECT_EQ(st.val_rows, 800);  // 8 of 40 episodes held out, whole
  EXPECT_LT(st.val_loss, 1e-3);
  EXPECT_GT(st.val_agreement, 0.95);
  EXPECT_EQ(pi.log_std()[0], 0.0f);
}

}  // namespace
}  // namespace tp
