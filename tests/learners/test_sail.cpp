// SAIL: the teacher buffer's replacement rule on hand-made trajectories, the discriminator's
// gradient (with its penalty) against finite differences, the imitation reward against a hand
// computation, resume and thread bit-identity, bad input, and learning a sparse task from the
// demonstrator.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "batch/vec_env.h"
#include "core/config.h"
#include "learners/off_policy_agent.h"
#include "learners/sail.h"
#include "learners/sail_discriminator.h"
#include "learners/teacher_buffer.h"
#include "tiny_tasks.h"

namespace tp {
namespace {

using testing::goal_walk_success;
using testing::tiny_env;
using testing::TinyKind;
using testing::TinyTask;

// A trajectory of T steps (obs dim 2, act dim 1) whose return `ret` is paid at its last step;
// obs[0] = tag + t.
Trajectory make_trajectory(int T, double ret, float tag) {
  Trajectory t;
  for (int s = 0; s < T; ++s) {
    const float o[2] = {tag + float(s), 0.5f}, o2[2] = {tag + float(s) + 1, 0.5f}, a[1] = {0.25f};
    t.append(o, a, s + 1 == T ? float(ret) : 0.0f, o2, s + 1 == T, 2, 1);
  }
  return t;
}

std::multiset<double> returns(const TeacherBuffer& b) {
  std::multiset<double> out;
  for (int k = 0; k < b.trajectories(); ++k) out.insert(b.trajectory(k).ret);
  return out;
}

TEST(TeacherBuffer, ABetterTrajectoryReplacesTheWorstAndAWorseOneDoesNot) {
  TeacherBuffer b(2, 1, 3, 40);
  // While not full, everything is taken, however poor (the demonstrations).
  EXPECT_TRUE(b.offer(make_trajectory(4, 2.0, 0)));
  EXPECT_TRUE(b.offer(make_trajectory(5, -1.0, 100)));
  EXPECT_TRUE(b.offer(make_trajectory(6, 3.0, 200)));
  EXPECT_TRUE(b.full());
  EXPECT_EQ(b.size(), 15);
  EXPECT_EQ(b.worst(), 1);
  EXPECT_DOUBLE_EQ(b.worst_return(), -1.0);
  EXPECT_DOUBLE_EQ(b.mean_return(), 4.0 / 3.0);
  // Worse than the worst, or only equal to it: refused, nothing changes.
  EXPECT_FALSE(b.accepts(-2.0));
  EXPECT_FALSE(b.offer(make_trajectory(3, -2.0, 300)));
  EXPECT_FALSE(b.offer(make_trajectory(3, -1.0, 300)));
  EXPECT_EQ(returns(b), (std::multiset<double>{-1.0, 2.0, 3.0}));
  EXPECT_EQ(b.size(), 15);
  // Better than the worst (though not than the rest): it takes the worst's slot.
  Trajectory better = make_trajectory(7, 0.5, 400);
  better.from_agent = true;
  EXPECT_TRUE(b.offer(better));
  EXPECT_EQ(b.trajectories(), 3);
  EXPECT_EQ(returns(b), (std::multiset<double>{0.5, 2.0, 3.0}));
  EXPECT_EQ(b.trajectory(1).obs[0], 400.0f);  // slot 1 held the worst
  EXPECT_EQ(b.size(), 4 + 7 + 6);
  EXPECT_EQ(b.from_agent(), 1);
  // With two equal lowest returns, the first in slot order goes.
  EXPECT_TRUE(b.offer(make_trajectory(2, 2.0, 500)));  // replaces 0.5 (slot 1)
  EXPECT_EQ(returns(b), (std::multiset<double>{2.0, 2.0, 3.0}));
  EXPECT_EQ(b.worst(), 0);
  EXPECT_TRUE(b.offer(make_trajectory(2, 2.5, 600)));
  EXPECT_EQ(b.trajectory(0).obs[0], 600.0f);
  EXPECT_EQ(b.trajectory(1).obs[0], 500.0f);
  // Many better offers: never more than 3 trajectories, never more than the capacity.
  for (int k = 0; k < 50; ++k) {
    b.offer(make_trajectory(1 + k % 13, 3.0 + k, float(1000 + 10 * k)));
    EXPECT_EQ(b.trajectories(), 3);
    EXPECT_LE(b.size(), b.capacity());
  }
  // One that would overflow the capacity is refused even though its return is higher.
  const int64_t before = b.size();
  const double worst = b.worst_return();
  EXPECT_FALSE(b.offer(make_trajectory(41, 1e9, 9000)));
  EXPECT_EQ(b.size(), before);
  EXPECT_DOUBLE_EQ(b.worst_return(), worst);
}

TEST(TeacherBuffer, DrawsAreUniformOverHeldTransitionsAndSaveLoadKeepsEverything) {
  TeacherBuffer b(2, 1, 2, 100);
  b.offer(make_trajectory(10, 1.0, 0));
  b.offer(make_trajectory(30, 2.0, 100));
  DdpgBatch batch;
  resize_batch(batch, 4000, 2, 1);
  Rng rng(5);
  b.sample(0, 4000, rng, batch);
  int second = 0;
  for (int j = 0; j < 4000; ++j) {
    const float x = batch.obs[size_t(j) * 2];
    const bool in_second = x >= 100;
    const int t = int(in_second ? x - 100 : x);
    ASSERT_GE(t, 0);
    ASSERT_LT(t, in_second ? 30 : 10);
    EXPECT_EQ(batch.next_obs[size_t(j) * 2], x + 1);
    EXPECT_EQ(batch.terminal[size_t(j)], t + 1 == (in_second ? 30 : 10) ? 1 : 0);
    second += in_second ? 1 : 0;
  }
  EXPECT_NEAR(second / 4000.0, 0.75, 0.03);  // 30 of the 40 transitions
  ByteWriter w;
  b.save(w);
  TeacherBuffer c(2, 1, 2, 100);
  ByteReader r(w.bytes(), "teacher");
  c.load(r);
  r.expect_done();
  ByteWriter w2;
  c.save(w2);
  EXPECT_EQ(w.bytes(), w2.bytes());
  EXPECT_EQ(c.size(), 40);
  TeacherBuffer other(2, 1, 3, 100);
  ByteReader r2(w.bytes(), "teacher");
  EXPECT_THROW(other.load(r2), std::runtime_error);
}

TEST(TeacherBuffer, TheNewestEpisodeOfAReplayBufferIsCopiedWithItsReturn) {
  ReplayBuffer rb({2, 1, 0, 1, 8});
  auto episode = [&](int T, float base) {
    for (int t = 0; t < T; ++t) {
      const float o[2] = {base + t, 0}, o2[2] = {base + t + 1, 0}, a[1] = {0.5f};
      rb.add(0, o, a, float(t) + 0.25f, o2, t + 1 == T, nullptr, t + 1 == T);
    }
  };
  episode(5, 0);
  episode(6, 50);  // wraps the ring of 8
  const Trajectory t = Trajectory::newest(rb, 6);
  ASSERT_EQ(t.length(), 6);
  for (int s = 0; s < 6; ++s) EXPECT_EQ(t.obs[size_t(s) * 2], 50.0f + s);
  EXPECT_EQ(t.terminal.back(), 1);
  EXPECT_DOUBLE_EQ(t.ret, 0.25 * 6 + 15);
}

// Central differences of the loss over every parameter, in double.
void check_disc_gradient(double ent, double gp) {
  const int in = 4, M = 6;
  SailDiscriminator<double> d(in, {5, 4});
  d.init(3);
  Rng r(11);
  for (double& p : d.params()) p += 0.3 * r.normal();  // away from the zero biases
  std::vector<double> x(size_t(in) * 2 * M), inter(size_t(in) * M);
  for (double& v : x) v = r.uniform(-1.5, 1.5);
  for (double& v : inter) v = r.uniform(-1.5, 1.5);
  d.loss_and_grad(x.data(), M, inter.data(), ent, gp);
  const std::vector<double> g = d.grads();
  double worst = 0;
  for (size_t i = 0; i < d.params().size(); ++i) {
    const double keep = d.params()[i], h = 1e-5;
    d.params()[i] = keep + h;
    const double up = d.loss_and_grad(x.data(), M, inter.data(), ent, gp).total;
    d.params()[i] = keep - h;
    const double down = d.loss_and_grad(x.data(), M, inter.data(), ent, gp).total;
    d.params()[i] = keep;
    const double num = (up - down) / (2 * h);
    worst = std::max(worst, std::abs(num - g[i]) / std::max(1e-6, std::abs(num) + std::abs(g[i])));
  }
  EXPECT_LT(worst, 1e-6) << "ent " << ent << " gp " << gp;
}

TEST(SailDiscriminator, GradientsMatchFiniteDifferencesWithAndWithoutThePenalty) {
  check_disc_gradient(0.0, 0.0);    // cross-entropy alone
  check_disc_gradient(0.3, 0.0);    // with the entropy bonus
  check_disc_gradient(0.0, 2.0);    // the penalty's double backpropagation
  check_disc_gradient(0.01, 10.0);  // the reference's weights
}

TEST(SailDiscriminator, TheLossTermsMatchAHandComputationAndFloatFollowsDouble) {
  const int in = 3, M = 2;
  SailDiscriminator<double> d(in, {4});
  d.init(8);
  std::vector<double> x = {0.1, -0.4, 0.9, 1.2, 0.3, -0.5, -0.7, 0.2, 0.6, 0.4, -1.1, 0.8};
  std::vector<double> inter = {0.5, 0.5, 0.5, -0.2, 0.1, 0.0};
  const double ent = 0.2;
  const SailDiscLoss L = d.loss_and_grad(x.data(), M, inter.data(), ent, 0.0);
  std::vector<double> z(d.logits(x.data(), 2 * M), d.logits(x.data(), 2 * M) + 2 * M);
  auto sp = [](double v) { return std::log1p(std::exp(v)); };
  auto sg = [](double v) { return 1 / (1 + std::exp(-v)); };
  const double agent = (sp(z[0]) + sp(z[1])) / 2, teacher = (sp(-z[2]) + sp(-z[3])) / 2;
  double h = 0;
  for (double v : z) h += (sp(v) - v * sg(v)) / 4;
  EXPECT_NEAR(L.bce_agent, agent, 1e-12);
  EXPECT_NEAR(L.bce_teacher, teacher, 1e-12);
  EXPECT_NEAR(L.entropy, h, 1e-12);
  EXPECT_NEAR(L.total, agent + teacher - ent * h, 1e-12);
  // The penalty by hand for a one-hidden-layer net: grad = W0^T ((1 - a^2) * w1).
  const SailDiscLoss P = d.loss_and_grad(x.data(), M, inter.data(), 0.0, 3.0);
  const MlpShape& s = d.shape();
  const double* W0 = d.params().data() + s.weight_offset(0);
  const double* b0 = d.params().data() + s.bias_offset(0);
  const double* w1 = d.params().data() + s.weight_offset(1);
  double pen = 0;
  for (int j = 0; j < M; ++j) {
    double g[3] = {0, 0, 0};
    for (int u = 0; u < 4; ++u) {
      double pre = b0[u];
      for (int k = 0; k < 3; ++k) pre += W0[k * 4 + u] * inter[size_t(j) * 3 + k];
      const double a = std::tanh(pre);
      for (int k = 0; k < 3; ++k) g[k] += W0[k * 4 + u] * (1 - a * a) * w1[u];
    }
    const double norm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    pen += (norm - 1) * (norm - 1) / M;
  }
  EXPECT_NEAR(P.penalty, 3.0 * pen, 1e-12);
  // The float network (sgemm) gives the same loss and gradient to float precision.
  SailDiscriminator<float> f(in, {4});
  for (size_t i = 0; i < f.params().size(); ++i) f.params()[i] = float(d.params()[i]);
  std::vector<float> xf(x.begin(), x.end()), inf(inter.begin(), inter.end());
  const SailDiscLoss Lf = f.loss_and_grad(xf.data(), M, inf.data(), 0.01, 10.0);
  const SailDiscLoss Ld = d.loss_and_grad(x.data(), M, inter.data(), 0.01, 10.0);
  EXPECT_NEAR(Lf.total, Ld.total, 1e-5);
  for (size_t i = 0; i < f.grads().size(); ++i) EXPECT_NEAR(f.grads()[i], d.grads()[i], 1e-4) << i;
}

TEST(SailDiscriminator, TheImitationRewardIsMinusLogOneMinusD) {
  // By hand: D = 1 / (1 + e^-z), r = -log(1 - D + 1e-8).
  for (double z : {-30.0, -3.0, -0.5, 0.0, 0.7, 4.0, 30.0}) {
    const double D = 1.0 / (1.0 + std::exp(-z));
    EXPECT_NEAR(imitation_reward(z), -std::log(1.0 - D + 1e-8), 1e-12) << z;
  }
  EXPECT_NEAR(imitation_reward(0.0), std::log(2.0), 1e-7);
  EXPECT_NEAR(imitation_reward(100.0), -std::log(1e-8), 1e-9);  // the cap
  EXPECT_GT(imitation_reward(1.0), imitation_reward(-1.0));     // more teacher-like pays more
}

// Small sizes for the tiny tasks.
void shrink(OffPolicyDef& d, SailDef& s, int demo_episodes, int T) {
  d.ddpg.hidden = {32, 32};
  d.batch = 64;
  d.demo_batch = 16;
  d.demo_episodes = demo_episodes;
  d.buffer_size = 5000;
  d.start_steps = 64;
  d.seed = 4;
  d.ddpg.seed = 5;
  s.disc_hidden = {16, 16};
  s.disc_batch = 32;
  s.disc_every = 64;
  s.disc_steps = 2;
  s.demo_buffer_size = demo_episodes * T;
  s.seed = 9;
}

TEST(Sail, TheAgentsRewardsAreTheImitationRewardPlusTheEnvironmentsByHand) {
  auto env = tiny_env(TinyKind::far_reach, 4, 1);
  OffPolicyDef d = sail_off_policy_defaults();
  SailDef s;
  shrink(d, s, 4, 40);
  s.imitation_coef = 0.3;
  s.env_coef = 0.5;
  SailAgent a(d, s, *env);
  a.iterate(64);  // demonstrations, then random steps (no updates before start_steps)
  Sail& sail = a.sail();
  DdpgBatch b;
  resize_batch(b, 8, 2, 1);
  Rng rng(2);
  sail.sample(0, 8, rng, b);
  const std::vector<float> env_reward = b.reward;
  std::vector<float> x(size_t(8) * 3);
  sail.inputs(b.obs.data(), b.act.data(), 8, x.data());
  const float* z = sail.discriminator().logits(x.data(), 8);
  std::vector<double> expect(8);
  for (int j = 0; j < 8; ++j) {
    const double D = 1.0 / (1.0 + std::exp(-double(z[j])));
    expect[size_t(j)] = 0.3 * -std::log(1.0 - D + 1e-8) + 0.5 * env_reward[size_t(j)];
  }
  sail.rewrite_rewards(b);
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(b.reward[size_t(j)], expect[size_t(j)], 1e-6) << j;
}

TEST(Sail, TheAgentsBetterEpisodesEnterTheTeacherBufferWhichStaysBounded) {
  // The bandit: one-step episodes, reward -|a - W s|^2; the demonstrator's a = 0 is mediocre,
  // so early random actions already beat the worst demonstration now and then.
  auto env = tiny_env(TinyKind::bandit, 8, 1);
  OffPolicyDef d = sail_off_policy_defaults();
  SailDef s;
  shrink(d, s, 12, 1);
  SailAgent a(d, s, *env);
  double worst = -1e9;
  int64_t last = 0;
  bool stopped_mixing = false;
  for (int k = 0; k < 12; ++k) {
    const OffPolicyStats st = a.iterate(64);
    const TeacherBuffer& t = a.sail().teacher();
    EXPECT_EQ(t.trajectories(), 12);
    EXPECT_EQ(t.size(), 12);
    EXPECT_GE(t.worst_return(), worst);  // the worst held return never falls
    worst = t.worst_return();
    EXPECT_GE(a.sail().replacements(), last);
    last = a.sail().replacements();
    if (last > 0) {
      EXPECT_FALSE(a.sail().mixing());  // mix_until_replaced
    }
    stopped_mixing = stopped_mixing || !a.sail().mixing();
    bool found = false;
    for (const auto& [key, v] : st.extension)
      if (key == "teacher_replacements") {
        found = true;
        EXPECT_EQ(v, double(last));
      }
    EXPECT_TRUE(found);
  }
  EXPECT_GT(last, 0);
  EXPECT_GT(a.sail().teacher().from_agent(), 0);
  EXPECT_TRUE(stopped_mixing);
}

// Random steps before the agent's first iteration, a different action per instance, so that the
// instances' episodes (far_reach ends on reaching the goal) are out of step.
void desynchronise(VecEnv& env, int steps) {
  Rng r(17);
  std::vector<float> a(size_t(env.size()) * env.act_dim());
  for (int t = 0; t < steps; ++t) {
    for (float& v : a) v = float(r.uniform(-1, 1));
    env.step(a.data());
  }
  env.take_episodes();
}

TEST(Sail, OnlyWholeEpisodesAreDemonstrationsOrOffered) {
  auto env = tiny_env(TinyKind::far_reach, 4, 1);
  desynchronise(*env, 5);
  OffPolicyDef d = sail_off_policy_defaults();
  SailDef s;
  shrink(d, s, 6, 40);
  SailAgent a(d, s, *env);
  const OffPolicyStats st = a.iterate(4 * 40);
  const TeacherBuffer& t = a.sail().teacher();
  ASSERT_EQ(t.trajectories(), 6);
  // The demonstrator reaches within 0.1 of +-0.8 at full speed from x = 0 in 14 steps, paid 1.
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(t.trajectory(k).length(), 14) << k;
    EXPECT_DOUBLE_EQ(t.trajectory(k).ret, 1.0) << k;
    EXPECT_EQ(t.trajectory(k).obs[0], 0.0f) << k;  // from the start
  }
  // The episodes the agent finished, less those it took over mid-way from the demonstrator.
  double offered = -1;
  for (const auto& [key, v] : st.extension)
    if (key == "teacher_offered") offered = v;
  const double episodes = double(st.episodes.size());
  EXPECT_LT(offered, episodes);
  EXPECT_GE(offered, episodes - 4);
  EXPECT_GT(st.demo_steps, 14);
}

TEST(Sail, ResumesBitIdenticallyAndThreadsChangeNothing) {
  for (TinyKind kind : {TinyKind::bandit, TinyKind::far_reach}) {
    const int T = kind == TinyKind::bandit ? 1 : 40;
    OffPolicyDef d = sail_off_policy_defaults();
    SailDef s;
    shrink(d, s, 6, T);  // 6 demonstrations on 4 instances: two episodes are handed on mid-way
    auto run = [&](int threads, bool resume) {
      auto env = tiny_env(kind, 4, threads);
      desynchronise(*env, 5);  // far_reach: some episodes are handed over mid-way
      auto agent = std::make_unique<SailAgent>(d, s, *env);
      for (int k = 0; k < 4; ++k) agent->iterate(64);
      if (resume) {
        const auto ck = agent->checkpoint();
        const auto es = env->save_state();
        agent.reset();
        env = tiny_env(kind, 4, threads);
        env->load_state(es);
        agent = SailAgent::load(ck, *env);
      }
      for (int k = 0; k < 4; ++k) agent->iterate(64);
      EXPECT_GT(agent->sail().discriminator().params().size(), 0u);
      return agent->checkpoint();
    };
    const auto straight = run(1, false);
    EXPECT_EQ(straight, run(1, true)) << int(kind);
    EXPECT_EQ(straight, run(2, false)) << int(kind);
  }
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

TEST(Sail, BadInputIsRefusedByName) {
  auto env = tiny_env(TinyKind::far_reach, 4, 1);
  auto read = [](Config c) {
    OffPolicyDef d = sail_off_policy_defaults();
    SailDef s;
    read_sail_def(c, d, s);
    c.reject_unknown("taskphase.sail");
  };
  Config unknown;
  unknown.set("disc_bogus", 1.0);
  const std::string u = error_of([&] { read(unknown); });
  EXPECT_NE(u.find("'disc_bogus' for taskphase.sail"), std::string::npos) << u;
  EXPECT_NE(u.find("disc_lr"), std::string::npos) << u;  // the known keys are listed
  Config lr;
  lr.set("disc_lr", 2.0);
  const std::string l = error_of([&] { read(lr); });
  EXPECT_NE(l.find("'disc_lr' = 2 is out of range; allowed [0, 1]"), std::string::npos) << l;
  Config hidden;
  hidden.set("disc_hidden", std::vector<double>{64, 0});
  EXPECT_NE(error_of([&] { read(hidden); }).find("disc_hidden"), std::string::npos);
  Config batch;
  batch.set("demo_batch", 256.0);
  EXPECT_NE(error_of([&] { read(batch); }).find("demo_batch"), std::string::npos);
  // Sizes against the env: 4 demonstrations of up to 40 steps need 160 transitions.
  OffPolicyDef d = sail_off_policy_defaults();
  SailDef s;
  shrink(d, s, 4, 40);
  s.demo_buffer_size = 100;
  const std::string small = error_of([&] { SailAgent a(d, s, *env); });
  EXPECT_NE(small.find("'demo_buffer_size' = 100"), std::string::npos) << small;
  EXPECT_NE(small.find("160"), std::string::npos) << small;
  s.demo_buffer_size = 160;
  OffPolicyDef r = d;
  r.relabel_k = 4;
  EXPECT_NE(error_of([&] { SailAgent a(r, s, *env); }).find("relabel_k"), std::string::npos);
  OffPolicyDef z = d;
  z.demo_episodes = 0;
  z.demo_batch = 0;
  EXPECT_NE(error_of([&] { SailAgent a(z, s, *env); }).find("demo_episodes"), std::string::npos);
  // Checkpoints: damaged, of the other kind, or for other sizes.
  SailAgent a(d, s, *env);
  a.iterate(64);
  std::vector<uint8_t> ck = a.checkpoint();
  EXPECT_TRUE(looks_like_sail_checkpoint(ck.data(), ck.size()));
  EXPECT_FALSE(looks_like_off_policy_checkpoint(ck.data(), ck.size()));
  EXPECT_NE(error_of([&] { OffPolicyAgent::load(ck, *env); }).find("not a taskphase off-policy"),
            std::string::npos);
  const auto plain = a.agent().checkpoint();
  EXPECT_NE(error_of([&] { SailAgent::load(plain, *env); }).find("not a taskphase SAIL"),
            std::string::npos);
  ck[ck.size() / 2] ^= 0x40;
  EXPECT_NE(error_of([&] { SailAgent::load(ck, *env); }).find("SAIL checkpoint"),
            std::string::npos);
  auto other = tiny_env(TinyKind::bandit, 4, 1);
  EXPECT_NE(error_of([&] { SailAgent::load(a.checkpoint(), *other); }).find("this env has"),
            std::string::npos);
}

// A checkpoint evaluated on longer episodes than it trained on (the tank's sealed 20480-step games
// after 2048-step training) loads: its teacher buffer is already filled and is not refilled there.
TEST(Sail, ACheckpointLoadsIntoAnEnvWithLongerEpisodes) {
  auto env = tiny_env(TinyKind::reach, 4, 1);  // 20 steps: 4 demonstrations need 80 transitions
  OffPolicyDef d = sail_off_policy_defaults();
  SailDef s;
  shrink(d, s, 4, 20);
  SailAgent a(d, s, *env);
  a.iterate(64);
  auto longer = tiny_env(TinyKind::far_reach, 4, 1);  // 40 steps: a new run would need 160
  EXPECT_NE(error_of([&] { SailAgent b(d, s, *longer); }).find("'demo_buffer_size' = 80"),
            std::string::npos);
  std::unique_ptr<SailAgent> loaded;
  ASSERT_NO_THROW(loaded = SailAgent::load(a.checkpoint(), *longer));
  // The same actor: the same actions and values on the same observations.
  const std::vector<float> obs(size_t(4) * 2, 0.5f);
  std::vector<float> act(4), act_a(4), logp(4), value(4), value_a(4);
  loaded->agent().act(obs.data(), 4, nullptr, true, act.data(), logp.data(), value.data());
  a.agent().act(obs.data(), 4, nullptr, true, act_a.data(), logp.data(), value_a.data());
  EXPECT_EQ(act, act_a);
  EXPECT_EQ(value, value_a);
}

TEST(Sail, TheTargetClipFollowsTheRewardRange) {
  auto read = [](Config c) {
    OffPolicyDef d = sail_off_policy_defaults();
    SailDef s;
    read_sail_def(c, d, s);
    return std::make_pair(d.ddpg.target_low, d.ddpg.target_high);
  };
  // The arm's rewards {0, 1} with the imitation reward in [-log(1 + 1e-8), -log(1e-8)], at
  // gamma 0.98 and coefficients 0.1 / 1: [0.1 * -1e-8, 0.1 * 18.42 + 1] / 0.02.
  const double imit_hi = -std::log(1e-8), imit_lo = -std::log1p(1e-8);
  auto [lo, hi] = read(Config{});
  EXPECT_NEAR(lo, 0.1 * imit_lo / 0.02, 1e-15);
  EXPECT_LE(lo, 0.0);
  EXPECT_GT(lo, -1e-6);
  EXPECT_NEAR(hi, (0.1 * imit_hi + 1.0) / 0.02, 1e-9);
  EXPECT_NEAR(hi, 142.1034, 1e-4);
  // Reach's {-1, 0}, another gamma and other coefficients.
  Config reach;
  reach.set("reward_low", -1.0);
  reach.set("reward_high", 0.0);
  reach.set("gamma", 0.9);
  reach.set("imitation_coef", 0.5);
  reach.set("env_coef", 2.0);
  std::tie(lo, hi) = read(reach);
  EXPECT_NEAR(lo, (0.5 * imit_lo - 2.0) / 0.1, 1e-9);
  EXPECT_NEAR(hi, 0.5 * imit_hi / 0.1, 1e-9);
  // The imitation reward alone (env_coef 0) on rewards that are never positive: still [~0, ...].
  Config alone;
  alone.set("env_coef", 0.0);
  alone.set("imitation_coef", 1.0);
  alone.set("reward_low", -1.0);
  std::tie(lo, hi) = read(alone);
  EXPECT_NEAR(lo, imit_lo / 0.02, 1e-12);
  EXPECT_NEAR(hi, imit_hi / 0.02, 1e-9);
  // A bound the config gives is kept; the other is still derived.
  Config given;
  given.set("target_high", 10.0);
  std::tie(lo, hi) = read(given);
  EXPECT_EQ(hi, 10.0);
  EXPECT_NEAR(lo, 0.1 * imit_lo / 0.02, 1e-15);
  // gamma 1 leaves a side with nonzero rewards unclipped.
  Config undiscounted;
  undiscounted.set("gamma", 1.0);
  std::tie(lo, hi) = read(undiscounted);
  EXPECT_EQ(lo, -1e30);
  EXPECT_EQ(hi, 1e30);
  // Bad ranges are named.
  Config upside;
  upside.set("reward_low", 1.0);
  upside.set("reward_high", 0.0);
  EXPECT_NE(error_of([&] { read(upside); }).find("'reward_low' = 1"), std::string::npos);
  Config crossed;
  crossed.set("target_low", 200.0);
  EXPECT_NE(error_of([&] { read(crossed); }).find("'target_low' = 200"), std::string::npos);
}

TEST(Sail, LearnsTheGoalWalkFromItsDemonstrator) {
  // 1-D goals anywhere in [-1, 1], reward 0 within 0.1 of the goal and -1 elsewhere, no goal
  // relabelling: SAIL from 16 demonstrations of the scripted walk.
  const auto t0 = std::chrono::steady_clock::now();
  auto env = tiny_env(TinyKind::goal_walk, 8, 1);
  OffPolicyDef d = sail_off_policy_defaults();
  d.ddpg.hidden = {64, 64};
  d.ddpg.gamma = 0.95;
  d.batch = 128;
  d.demo_batch = 64;
  d.demo_episodes = 16;
  d.buffer_size = 50000;
  d.start_steps = 320;
  d.updates_per_step = 0.5;
  d.seed = 6;
  d.ddpg.seed = 7;
  SailDef s;
  s.disc_hidden = {32, 32};
  s.disc_batch = 128;
  s.demo_buffer_size = 16 * 40;
  s.seed = 8;
  SailAgent a(d, s, *env);
  const double before = goal_walk_success(a.agent());
  std::printf("goal_walk: success %.3f before", before);
  for (int k = 1; k <= 50; ++k) {
    a.iterate(8 * 40);
    if (k % 5 == 0) std::printf(", %.3f after %d", goal_walk_success(a.agent()), k);
  }
  const double success = goal_walk_success(a.agent());
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(" (%.1f s, %d replacements)\n", secs, int(a.sail().replacements()));
  EXPECT_LT(before, 0.3);
  EXPECT_GE(success, 0.9);
  EXPECT_GT(a.sail().replacements(), 0);
  EXPECT_LT(secs, 60.0);
}

}  // namespace
}  // namespace tp
