// PPO's guide term (an auxiliary imitation loss towards the demonstrator): weight schedule, rows it
// covers, identity at weight 0, refusal without labels, checkpoints, and what it teaches.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "learners/gae.h"
#include "learners/ppo.h"
#include "ppo_on_tiny_task.h"
#include "tiny_tasks.h"

namespace tp {
namespace {

using testing::TinyKind;
using testing::TinyTask;

struct Guided : testing::PpoOnTinyTask {
  Guided(TinyKind kind, int n, const Config& c, double beta, int threads = 2)
      : PpoOnTinyTask(kind, n, c, threads, beta, 7) {}
  PpoStats iterate(int T, bool label) {
    collector->collect(*env, ppo->policy(), mixer->always_agent() ? nullptr : mixer.get(), T, ro,
                       false, label);
    return ppo->update(ro);
  }
  int successes() {
    VecEnv eval(std::make_unique<TinyTask>(TinyKind::far_reach, 100), 1234, 2);
    RolloutCollector col(100, 1, 5);
    Rollout r;
    col.collect(eval, ppo->policy(), nullptr, 40, r, true);
    int k = 0;
    for (const auto& ep : r.episodes) k += ep.episode == 0 && ep.info[0] > 0.5;
    return k;
  }
};

Config plain_config() {
  Config c;
  c.set("hidden", std::vector<double>{32, 32});
  c.set("lr", 1e-3);
  c.set("epochs", 4.0);
  c.set("minibatch", 256.0);
  c.set("gamma", 0.95);
  c.set("seed", 3.0);
  return c;
}

Config guide_config(double coef, const char* on) {
  Config c = plain_config();
  c.set("guide_coef", coef);
  c.set("guide_on", std::string(on));
  return c;
}

TEST(GuideTerm, WeightDecaysPerUpdateAndCoversTheNamedRows) {
  Config c = guide_config(0.5, "all");
  c.set("guide_decay", 0.9);
  Guided all(TinyKind::far_reach, 32, c, 1.0);
  for (int k = 0; k < 4; ++k) {
    const PpoStats s = all.iterate(16, true);
    EXPECT_EQ(s.guide_coef, 0.5 * std::pow(0.9, k)) << k;
    EXPECT_EQ(s.guide_share, 1.0);  // every row carries the demonstrator's label
    EXPECT_GT(s.guide_loss, 0.0);
  }
  // The label is the script's action on every row, also where the agent acted.
  ASSERT_EQ(all.ro.expert_actions.size(), all.ro.actions.size());
  for (size_t k = 0; k < all.ro.expert_actions.size(); ++k)
    EXPECT_EQ(std::abs(all.ro.expert_actions[k]), 1.0f);

  // guide_on = demo: only the scripted demonstrator rows (flag 1), not the randomly injected ones.
  Guided demo(TinyKind::far_reach, 64, guide_config(0.5, "demo"), 0.5);
  const PpoStats s = demo.iterate(32, false);
  size_t scripted = 0;
  for (uint8_t d : demo.ro.demo) scripted += d == 1;
  const double share = double(scripted) / demo.ro.demo.size();
  EXPECT_GT(share, 0.3);
  EXPECT_LT(share, 0.5);
  // Minibatches are drawn without replacement and cover the batch each epoch exactly once.
  EXPECT_NEAR(s.guide_share, share, 1e-12);
}

// guide_filter = advantage: a row keeps its label unless the agent acted there and its raw GAE
// advantage (computed here outside the learner, reward normalisation off) is positive.
TEST(GuideTerm, AdvantageFilterLeavesTheAgentsBetterStepsToPpo) {
  Config c = guide_config(0.5, "all");
  c.set("guide_filter", std::string("advantage"));
  c.set("norm_reward", false);
  Guided g(TinyKind::far_reach, 64, c, 0.5);
  g.collector->collect(*g.env, g.ppo->policy(), g.mixer.get(), 32, g.ro, false, true);
  const Rollout& ro = g.ro;
  const int T = ro.T, N = ro.N;
  std::vector<float> adv(size_t(T) * N), ret(adv.size());
  compute_gae(T, N, ro.rewards.data(), ro.values.data(), ro.terminated.data(),
              ro.truncated.data(), ro.final_values.data(), ro.last_values.data(), 0.95, 0.95,
              adv.data(), ret.data());
  size_t kept = 0, agent_better = 0, scripted = 0;
  for (size_t k = 0; k < adv.size(); ++k) {
    const bool drop = ro.demo[k] == 0 && adv[k] > 0;
    kept += !drop;
    agent_better += drop;
    scripted += ro.demo[k] != 0;
  }
  ASSERT_GT(agent_better, adv.size() / 20);  // the filter has rows to drop, and rows to keep
  ASSERT_GT(scripted, adv.size() / 5);
  const PpoStats s = g.ppo->update(g.ro);
  EXPECT_NEAR(s.guide_share, double(kept) / adv.size(), 1e-12);
  EXPECT_LT(s.guide_share, 1.0);

  Config bad = guide_config(1.0, "all");
  bad.set("guide_filter", std::string("q"));
  try {
    read_ppo_def(bad, 2, 1);
    FAIL() << "an unknown guide_filter was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("guide_filter"), std::string::npos) << e.what();
  }
}

TEST(GuideTerm, OffByDefaultAndBitIdenticalToPlainPpoAtZero) {
  Config a = guide_config(0.0, "all");
  Config b = plain_config();
  Guided ga(TinyKind::reach, 32, a, 0.5), gb(TinyKind::reach, 32, b, 0.5);
  for (int k = 0; k < 3; ++k) {
    const PpoStats s = ga.iterate(16, false);
    gb.iterate(16, false);
    EXPECT_EQ(s.guide_coef, 0.0);
    EXPECT_EQ(s.guide_share, 0.0);
  }
  EXPECT_EQ(ga.ppo->policy().params(), gb.ppo->policy().params());
}

TEST(GuideTerm, RefusesRolloutsWithoutLabelsAndUnknownRows) {
  Guided g(TinyKind::reach, 16, guide_config(1.0, "all"), 1.0);
  g.collector->collect(*g.env, g.ppo->policy(), nullptr, 8, g.ro);  // no labels
  try {
    g.ppo->update(g.ro);
    FAIL() << "an unlabelled rollout was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("guide_on=all"), std::string::npos) << e.what();
  }
  Config bad = guide_config(1.0, "every");
  try {
    read_ppo_def(bad, 2, 1);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("guide_on"), std::string::npos) << e.what();
  }
  Config neg = guide_config(-1.0, "all");
  EXPECT_THROW(read_ppo_def(neg, 2, 1), ConfigError);
}

TEST(GuideTerm, CheckpointKeepsItsSettingsAndContinuesBitIdentically) {
  Config c = guide_config(0.3, "all");
  c.set("guide_decay", 0.8);
  c.set("guide_loss", std::string("mse"));
  c.set("guide_filter", std::string("advantage"));
  Guided g(TinyKind::far_reach, 16, c, 1.0);
  g.iterate(8, true);
  const auto bytes = g.ppo->save();
  g.iterate(8, true);
  const Rollout second = g.ro;
  auto loaded = Ppo::load(bytes, &g.env->pool());
  EXPECT_EQ(loaded->def().guide_coef, 0.3);
  EXPECT_EQ(loaded->def().guide_decay, 0.8);
  EXPECT_EQ(loaded->def().guide_on, GuideOn::all);
  EXPECT_EQ(loaded->def().guide_loss, BcLoss::mse);
  EXPECT_EQ(loaded->def().guide_filter, GuideFilter::advantage);
  loaded->update(second);
  EXPECT_EQ(loaded->policy().params(), g.ppo->policy().params());
}

// With the agent in full control (beta = 1) and the sparse far-reach reward, which undirected
// exploration practically never finds, the demonstrator's labels on the agent's own states teach
// the task; without them PPO finds at most one side in the same budget. Measured (seed 3): 100 of
// 100 after 3 updates with the guide term, 43 of 100 without (it pushes one way: goals are +-0.8).
TEST(GuideTerm, LabelsOnTheAgentsOwnStatesTeachTheSparseTask) {
  Guided guided(TinyKind::far_reach, 64, guide_config(1.0, "all"), 1.0);
  Guided plain(TinyKind::far_reach, 64, guide_config(0.0, "all"), 1.0);
  EXPECT_LT(guided.successes(), 20);
  for (int k = 0; k < 3; ++k) {
    guided.iterate(40, true);
    plain.iterate(40, false);
  }
  const int g = guided.successes(), p = plain.successes();
  std::printf("far reach after 3 updates: guided %d, plain %d of 100\n", g, p);
  EXPECT_GE(g, 90);
  EXPECT_LE(p, 60);
}

}  // namespace
}  // namespace tp
