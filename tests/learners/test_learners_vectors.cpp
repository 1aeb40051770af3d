// Hand-computed vectors of learners.md §10.2 and the property tests of §10.3 that need no env.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/rng.h"
#include "learners/actor_critic.h"
#include "learners/adam.h"
#include "learners/gae.h"
#include "learners/gemm.h"
#include "learners/mlp.h"
#include "learners/normalizer.h"
#include "learners/ppo_loss.h"

namespace tp {
namespace {

TEST(Adam, MatchesHandComputedSteps) {
  std::vector<double> theta{1.0, -2.0};
  Adam<double> adam(2);
  AdamDef d;
  d.lr = 0.1;
  d.eps = 1e-5;
  std::vector<double> g1{0.5, -0.1};
  adam.step(theta.data(), g1.data(), 1.0, d);
  EXPECT_NEAR(theta[0], 0.9000020000, 1e-10);
  EXPECT_NEAR(theta[1], -1.9000099990, 1e-10);
  EXPECT_NEAR(adam.m()[0], 0.05, 1e-15);
  EXPECT_NEAR(adam.m()[1], -0.01, 1e-15);
  EXPECT_NEAR(adam.v()[0], 2.5e-4, 1e-18);
  EXPECT_NEAR(adam.v()[1], 1e-5, 1e-18);
  std::vector<double> g2{-0.3, 0.2};
  adam.step(theta.data(), g2.data(), 1.0, d);
  EXPECT_NEAR(theta[0], 0.8808526609, 1e-10);
  EXPECT_NEAR(theta[1], -1.9366180368, 1e-10);
  EXPECT_EQ(adam.steps(), 2);
}

TEST(GradClip, GlobalNormVector) {
  std::vector<float> g{3.0f, 4.0f};
  const double n = clip_grad_norm(g.data(), 2, 0.5);
  EXPECT_DOUBLE_EQ(n, 5.0);
  EXPECT_NEAR(g[0], 0.29999994, 1e-7);
  EXPECT_NEAR(g[1], 0.39999992, 1e-7);
  std::vector<float> small{0.1f, 0.2f};
  clip_grad_norm(small.data(), 2, 0.5);
  EXPECT_EQ(small[0], 0.1f);
  EXPECT_EQ(small[1], 0.2f);
}

// The M = 4 minibatch of §10.2, every intermediate and gradient.
struct Table {
  std::vector<double> a{0.2, -0.4, 0.9, 0.0}, mu{0.1, -0.1, 0.6, 0.3},
      logp_old{-0.85, -0.2, -0.6, -0.4}, A{1, -1, 2, 0}, v_old{0.5, 0.0, 1.0, -0.5},
      v_new{0.9, 0.1, 0.7, -0.4}, R{1.5, -0.3, 0.6, 0.2};
  double log_std = -0.5;
};

TEST(PpoLoss, HandComputedMinibatch) {
  Table t;
  PolicyBatch<double> b;
  b.M = 4;
  b.A = 1;
  b.mean = t.mu.data();
  b.log_std = &t.log_std;
  b.act = t.a.data();
  b.logp_b = t.logp_old.data();
  b.adv = t.A.data();
  PolicyLossDef def;
  def.clip = 0.2;
  def.ent_coef = 0.005;
  PolicyLossWork w;
  std::vector<double> dmu(4), dv(4);
  double dls = 0;
  PolicyLossStats st;
  const double lp = policy_loss(b, def, w, dmu.data(), &dls, &st);
  const double logp[] = {-0.432530, -0.541261, -0.541261, -0.541261};
  const double ratio[] = {1.518116, 0.710873, 1.060498, 0.868262};
  const double advn[] = {0.387298, -1.161895, 1.161895, -0.387298};
  const double surr[] = {-0.464758, 0.929516, -1.232188, 0.336277};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(w.logp[i], logp[i], 1e-6);
    EXPECT_NEAR(w.ratio[i], ratio[i], 1e-6);
    EXPECT_NEAR(w.advn[i], advn[i], 1e-6);
    EXPECT_NEAR(w.ell[i], surr[i], 1e-6);  // the spec's per-sample term max(-A r, -A clip(r))
  }
  EXPECT_NEAR(st.loss, -0.107788, 1e-6);
  EXPECT_NEAR(st.entropy, 0.918939, 1e-6);
  EXPECT_NEAR(st.approx_kl, 0.041016, 1e-5);
  EXPECT_DOUBLE_EQ(st.clip_frac, 0.5);
  const double lv = value_loss(4, t.v_new.data(), t.v_old.data(), t.R.data(), ValueLoss::clipped,
                               0.2, 0.5, dv.data());
  EXPECT_NEAR(lv, 0.150000, 1e-6);
  EXPECT_NEAR(lp + 0.5 * lv, -0.037383, 1e-6);
  std::vector<double> dv_mse(4);
  EXPECT_NEAR(value_loss(4, t.v_new.data(), t.v_old.data(), t.R.data(), ValueLoss::mse, 0.2, 0.5,
                         dv_mse.data()),
              0.222500, 1e-9);
  const double g_mu[] = {0, 0, -0.251207, -0.068557};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(dmu[i], g_mu[i], 1e-6);
  EXPECT_NEAR(dls, 0.164183, 1e-6);
  const double g_v[] = {0, 0.05, 0, -0.075};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(dv[i], g_v[i], 1e-12);
}

TEST(PpoLoss, AdvantageNormalisationUsesUnbiasedStd) {
  // Two samples: the n-1 std of (1, 3) is sqrt(2), so the normalised values are +-1/sqrt(2).
  std::vector<double> a{0, 0}, mu{0, 0}, lp{0, 0}, adv{1, 3};
  double ls = 0;
  PolicyBatch<double> b{2, 1, mu.data(), &ls, a.data(), lp.data(), adv.data(), nullptr};
  PolicyLossWork w;
  std::vector<double> dmu(2);
  double dls;
  policy_loss(b, PolicyLossDef{}, w, dmu.data(), &dls, nullptr);
  EXPECT_NEAR(w.advn[0], -1.0 / std::sqrt(2.0), 1e-8);
  EXPECT_NEAR(w.advn[1], 1.0 / std::sqrt(2.0), 1e-8);
}

TEST(PpoLoss, DemoTermWithoutDemoStepsIsPlainPpoBitForBit) {
  Rng rng(3);
  const int M = 64, A = 3;
  std::vector<double> mu(M * A), act(M * A), lp(M), adv(M), ls{-0.3, 0.1, 0.0};
  for (auto& x : mu) x = rng.normal();
  for (auto& x : act) x = rng.normal();
  for (auto& x : lp) x = -3 + 0.5 * rng.normal();
  for (auto& x : adv) x = rng.normal();
  std::vector<uint8_t> demo(M, 0);
  PolicyBatch<double> plain{M, A, mu.data(), ls.data(), act.data(), lp.data(), adv.data(), nullptr};
  PolicyBatch<double> mixed = plain;
  mixed.demo = demo.data();
  for (IsNorm norm : {IsNorm::demo_only, IsNorm::code}) {
    PolicyLossDef dp, dm;
    dp.demo = DemoTerm::ppo_clip;
    dm.demo = DemoTerm::sn_clip;
    dm.norm = norm;
    dp.ent_coef = dm.ent_coef = 0.005;
    PolicyLossWork w1, w2;
    std::vector<double> g1(M * A), g2(M * A), s1(A), s2(A);
    const double l1 = policy_loss(plain, dp, w1, g1.data(), s1.data(), nullptr);
    const double l2 = policy_loss(mixed, dm, w2, g2.data(), s2.data(), nullptr);
    EXPECT_EQ(l1, l2);
    EXPECT_EQ(g1, g2);
    EXPECT_EQ(s1, s2);
  }
}

TEST(PpoLoss, DemoTermEdgeCasesStayFinite) {
  const int M = 8, A = 2;
  std::vector<double> mu(M * A, 0.0), act(M * A, 1.0), lp(M, -0.6694), adv(M), ls{0, 0};
  for (int i = 0; i < M; ++i) adv[i] = i - 3.5;
  for (int share : {0, M}) {  // empty L (all demonstrator) and empty D
    std::vector<uint8_t> demo(M, 0);
    for (int i = 0; i < share; ++i) demo[i] = 1;
    for (DemoTerm t : {DemoTerm::sn_clip, DemoTerm::truncated, DemoTerm::ignore}) {
      PolicyBatch<double> b{M,          A,         mu.data(),  ls.data(),
                            act.data(), lp.data(), adv.data(), demo.data()};
      PolicyLossDef d;
      d.demo = t;
      d.rho_bar = 0.5;
      PolicyLossWork w;
      std::vector<double> g(M * A), gs(A);
      PolicyLossStats st;
      const double l = policy_loss(b, d, w, g.data(), gs.data(), &st);
      EXPECT_TRUE(std::isfinite(l));
      for (double x : g) EXPECT_TRUE(std::isfinite(x));
      if (t == DemoTerm::truncated && share > 0) {
        // Truncated weights never exceed rho_bar: each demo sample's dlogp is -A * c / M.
        for (int i = 0; i < M; ++i)
          EXPECT_LE(std::abs(w.dlogp[i]), std::abs(w.advn[i]) * 0.5 / M + 1e-15);
      }
    }
  }
  // A huge log-ratio is limited, counted and gives no gradient.
  std::vector<double> lp_far(M, -100.0);
  std::vector<uint8_t> none(M, 0);
  PolicyBatch<double> b{M,          A,          mu.data(), ls.data(), act.data(), lp_far.data(),
                        adv.data(), none.data()};
  PolicyLossWork w;
  std::vector<double> g(M * A), gs(A);
  PolicyLossStats st;
  EXPECT_TRUE(std::isfinite(policy_loss(b, PolicyLossDef{}, w, g.data(), gs.data(), &st)));
  EXPECT_EQ(st.ratio_limited, M);
  for (double x : g) EXPECT_EQ(x, 0.0);
}

// §10.2 GAE: one instance, gamma 0.9, lambda 0.8, a termination at t = 2 and a truncation at 4.
struct GaeCase {
  std::vector<float> r{1, 0, 0, 2, 1}, v{0.5f, 0.4f, 0.3f, 0.2f, 0.1f};
  std::vector<uint8_t> term{0, 0, 1, 0, 0}, trunc{0, 0, 0, 0, 1};
  std::vector<float> fv{0, 0, 0, 0, 0.6f};
  float last = 0.0f;  // unused: the last step is a truncation
};

TEST(Gae, TerminationAndTruncation) {
  GaeCase c;
  std::vector<float> adv(5), ret(5);
  compute_gae(5, 1, c.r.data(), c.v.data(), c.term.data(), c.trunc.data(), c.fv.data(), &c.last,
              0.9, 0.8, adv.data(), ret.data());
  const double ea[] = {0.61088, -0.346, -0.3, 2.9268, 1.44};
  const double er[] = {1.11088, 0.054, 0.0, 3.1268, 1.54};
  for (int t = 0; t < 5; ++t) {
    EXPECT_NEAR(adv[t], ea[t], 1e-6);
    EXPECT_NEAR(ret[t], er[t], 1e-6);
  }
  // Not the result of treating the truncation as a termination...
  GaeCase wrong1;
  wrong1.term[4] = 1;
  std::vector<float> a1(5), r1(5);
  compute_gae(5, 1, wrong1.r.data(), wrong1.v.data(), wrong1.term.data(), wrong1.trunc.data(),
              wrong1.fv.data(), &wrong1.last, 0.9, 0.8, a1.data(), r1.data());
  EXPECT_NEAR(a1[3], 2.538, 1e-5);
  EXPECT_NEAR(a1[4], 0.9, 1e-6);
  EXPECT_GT(std::abs(adv[3] - 2.538f), 0.3);
  EXPECT_GT(std::abs(adv[4] - 0.9f), 0.3);
  // ...nor of ignoring the termination at t = 2.
  const double ignored[] = {1.796614, 1.300853, 1.987296};
  for (int t = 0; t < 3; ++t) EXPECT_GT(std::abs(adv[t] - ignored[t]), 0.5);
  GaeCase wrong2;
  wrong2.term[2] = 0;
  std::vector<float> a2(5), r2(5);
  compute_gae(5, 1, wrong2.r.data(), wrong2.v.data(), wrong2.term.data(), wrong2.trunc.data(),
              wrong2.fv.data(), &wrong2.last, 0.9, 0.8, a2.data(), r2.data());
  for (int t = 0; t < 3; ++t) EXPECT_NEAR(a2[t], ignored[t], 1e-5);
}

TEST(Gae, InstancesAreIndependentAndRolloutEndBootstraps) {
  // Two instances interleaved [T x N]; instance 1 bootstraps from last_values at T - 1.
  const int T = 3, N = 2;
  std::vector<float> r{1, 0, 1, 0, 1, 0}, v{0, 1, 0, 1, 0, 1};
  std::vector<uint8_t> z(6, 0);
  std::vector<float> fv(6, 0), last{0, 2}, adv(6), ret(6);
  compute_gae(T, N, r.data(), v.data(), z.data(), z.data(), fv.data(), last.data(), 0.5, 1.0,
              adv.data(), ret.data());
  // Instance 1: rewards 0, V = 1 everywhere, bootstrap 2: returns are 0.5^(3-t) * 2 discounted.
  EXPECT_NEAR(ret[2 * N + 1], 0.5 * 2.0, 1e-6);
  EXPECT_NEAR(ret[1 * N + 1], 0.25 * 2.0, 1e-6);
  EXPECT_NEAR(ret[0 * N + 1], 0.125 * 2.0, 1e-6);
  // Instance 0: rewards 1, V = 0, last 0: returns 1 + 0.5 + 0.25, 1 + 0.5, 1.
  EXPECT_NEAR(ret[0], 1.75, 1e-6);
  EXPECT_NEAR(ret[2], 1.5, 1e-6);
  EXPECT_NEAR(ret[4], 1.0, 1e-6);
}

TEST(Normalizer, MergingBatchesEqualsTwoPassStatistics) {
  Rng rng(11);
  const int d = 3;
  RunningMeanStd rms(d);
  std::vector<double> all;
  for (int b = 0; b < 7; ++b) {
    const int n = 5 + 3 * b;
    std::vector<double> rows(n * d);
    for (auto& x : rows) x = 4.0 + 3.0 * rng.normal();
    rms.update(rows.data(), n);
    all.insert(all.end(), rows.begin(), rows.end());
  }
  // Include the prior pseudo-count 1e-4 at mean 0, var 1 in the reference, as the formula does.
  const int n = static_cast<int>(all.size() / d);
  for (int j = 0; j < d; ++j) {
    double s = 0;
    for (int i = 0; i < n; ++i) s += all[i * d + j];
    const double c0 = 1e-4, tot = n + c0;
    const double mean = s / tot;
    double m2 = c0 * (1.0 + mean * mean);
    for (int i = 0; i < n; ++i) m2 += (all[i * d + j] - mean) * (all[i * d + j] - mean);
    EXPECT_NEAR(rms.mean()[j], mean, 1e-12 * std::abs(mean));
    EXPECT_NEAR(rms.var()[j], m2 / tot, 1e-12 * (m2 / tot));
  }
  EXPECT_NEAR(rms.count(), n + 1e-4, 1e-9);
}

TEST(Normalizer, ObservationClipAndFreeze) {
  ObsNormalizer on(2, true, 5.0);
  std::vector<float> rows{0, 0, 2, 4, 4, 8};
  on.update(rows.data(), 3, 3);
  std::vector<float> x{1000.0f, -1000.0f}, y(2);
  on.normalize(x.data(), 1, y.data());
  EXPECT_EQ(y[0], 5.0f);
  EXPECT_EQ(y[1], -5.0f);
  // normalize() never changes the statistics (frozen unless update() is called).
  const auto m = on.stats().mean();
  on.normalize(rows.data(), 3, rows.data());
  EXPECT_EQ(on.stats().mean(), m);
  ObsNormalizer off(2, false);
  on.update(x.data(), 1, 1);
  off.normalize(x.data(), 1, y.data());
  EXPECT_EQ(y[0], 1000.0f);
}

TEST(Normalizer, RewardScaleWithoutMeanAndResetAtEpisodeEnd) {
  RewardNormalizer rn(2, 0.9, true);
  const int T = 50, N = 2;
  std::vector<float> r(T * N, 1.0f), out(T * N);
  std::vector<uint8_t> term(T * N, 0), trunc(T * N, 0);
  for (int t = 9; t < T; t += 10) trunc[t * N + 1] = 1;
  rn.apply(T, N, r.data(), term.data(), trunc.data(), out.data());
  for (float x : out) EXPECT_GT(x, 0.0f);  // no mean subtraction: positive stays positive
  EXPECT_GT(rn.var(), 0.0);
  EXPECT_FLOAT_EQ(out[(T - 1) * N], float(1.0 / std::sqrt(rn.var() + 1e-8)));
}

TEST(OrthogonalInit, RowsOrColumnsAreOrthonormalTimesGain) {
  for (auto [out, in, gain] : {std::tuple{7, 5, 1.0}, {5, 7, std::sqrt(2.0)}, {3, 64, 0.01}}) {
    std::vector<double> w(out * in);
    orthogonal_init(out, in, gain, 42, w.data());
    Eigen::Map<Eigen::MatrixXd> W(w.data(), out, in);
    const Eigen::MatrixXd G =
        out <= in ? Eigen::MatrixXd(W * W.transpose()) : Eigen::MatrixXd(W.transpose() * W);
    const int k = std::min(out, in);
    EXPECT_LT((G - gain * gain * Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-5);
    std::vector<double> w2(out * in);
    orthogonal_init(out, in, gain, 42, w2.data());
    EXPECT_EQ(w, w2);
    orthogonal_init(out, in, gain, 43, w2.data());
    EXPECT_NE(w, w2);
  }
}

TEST(ActorCritic, StoredActionIsThePreClipSampleAndLogpIsOnIt) {
  ActorCriticDef d;
  d.obs_dim = 4;
  d.act_dim = 2;
  d.hidden = {8};
  d.normalize_obs = false;
  d.log_std_init = 0.5;  // std e^0.5: samples often land outside [-1, 1]
  ActorCritic ac(d, nullptr);
  const int n = 256;
  Rng rng(5);
  std::vector<float> obs(n * 4), noise(n * 2), act(n * 2), logp(n), v(n);
  for (auto& x : obs) x = float(rng.normal());
  for (auto& x : noise) x = float(rng.normal());
  ac.act(obs.data(), n, noise.data(), false, act.data(), logp.data(), v.data());
  int outside = 0;
  std::vector<float> mean(act.size()), lp0(n), v0(n);
  ac.act(obs.data(), n, noise.data(), true, mean.data(), lp0.data(), v0.data());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 2; ++j) {
      const size_t k = size_t(i) * 2 + j;
      EXPECT_FLOAT_EQ(act[k], mean[k] + std::exp(0.5f) * noise[k]);
      outside += std::abs(act[k]) > 1.0f;
    }
  EXPECT_GT(outside, 20);
  for (int i = 0; i < n; ++i) {
    const double z0 = noise[2 * i], z1 = noise[2 * i + 1];
    EXPECT_NEAR(logp[i], -0.5 * (z0 * z0 + z1 * z1) - 2 * 0.5 - 2 * kHalfLog2Pi, 1e-4);
  }
}

}  // namespace
}  // namespace tp

namespace tp {
namespace {

TEST(Gemm, EveryTransposeMatchesDoubleReference) {
  Rng rng(21);
  const int m = 37, n = 29, k = 41;
  for (bool ta : {false, true})
    for (bool tb : {false, true}) {
      Eigen::MatrixXf A(ta ? k : m, ta ? m : k), B(tb ? n : k, tb ? k : n), C(m, n);
      for (int i = 0; i < A.size(); ++i) A.data()[i] = float(rng.normal());
      for (int i = 0; i < B.size(); ++i) B.data()[i] = float(rng.normal());
      sgemm(ta, tb, m, n, k, A.data(), int(A.rows()), B.data(), int(B.rows()), C.data(), m);
      const Eigen::MatrixXd Ad = A.cast<double>(), Bd = B.cast<double>();
      const Eigen::MatrixXd ref =
          (ta ? Eigen::MatrixXd(Ad.transpose()) : Ad) * (tb ? Eigen::MatrixXd(Bd.transpose()) : Bd);
      EXPECT_LT((C.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-4 * ref.cwiseAbs().maxCoeff())
          << gemm_backend() << " ta=" << ta << " tb=" << tb;
    }
}

}  // namespace
}  // namespace tp

namespace tp {
namespace {

// evaluate() works in cache-sized blocks of columns; its outputs are forward()'s up to the last
// bits the BLAS changes with a product's shape (it picks kernels by size), including a ragged last
// block, and a block's own results never depend on the rest of the batch.
void expect_close(const std::vector<float>& a, const std::vector<float>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size());
  float worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  float scale = 0;
  for (float v : a) scale = std::max(scale, std::abs(v));
  EXPECT_LE(worst, 1e-5f * scale) << what << " " << gemm_backend();
}

TEST(Mlp, BlockedEvaluateMatchesForward) {
  for (Activation act : {Activation::tanh, Activation::relu}) {
    MlpShape shape;
    shape.in = 19;
    shape.hidden = {512, 384};
    shape.out = 3;
    shape.act = act;
    std::vector<float> params(shape.param_count());
    Rng rng(23);
    for (auto& p : params) p = float(rng.normal() * 0.1);
    const int n = 1500;  // 512 x 1500 floats is 3 MB: blocks of 512 columns, the last of 476
    std::vector<float> x(size_t(shape.in) * n);
    for (auto& v : x) v = float(rng.normal());
    Mlp<float> a(shape), b(shape);
    a.forward(params.data(), x.data(), n);
    b.evaluate(params.data(), x.data(), n);
    const std::vector<float> fa(a.output(), a.output() + size_t(shape.out) * n);
    const std::vector<float> fb(b.output(), b.output() + size_t(shape.out) * n);
    expect_close(fa, fb, act == Activation::tanh ? "tanh" : "relu");
    // The first 512 columns alone (one block) give the blocked evaluation's first block exactly.
    Mlp<float> c(shape);
    c.evaluate(params.data(), x.data(), 512);
    EXPECT_EQ(std::vector<float>(c.output(), c.output() + size_t(shape.out) * 512),
              std::vector<float>(fb.begin(), fb.begin() + size_t(shape.out) * 512));
    // A blocked evaluate keeps one block's activations: a backward must refuse...
    std::vector<float> grads(params.size()), dout(size_t(shape.out) * n, 1.0f);
    EXPECT_THROW(b.backward(params.data(), grads.data(), x.data(), n, dout.data(), nullptr),
                 std::logic_error);
    // ...until a forward has stored them again.
    b.forward(params.data(), x.data(), n);
    EXPECT_NO_THROW(b.backward(params.data(), grads.data(), x.data(), n, dout.data(), nullptr));
  }
}

TEST(ActorCritic, ActOnALargeBatchEqualsTheTrainingForward) {
  ActorCriticDef d;
  d.obs_dim = 64;
  d.act_dim = 3;
  d.hidden = {512, 512};
  d.shared = false;
  d.normalize_obs = false;
  ActorCritic ac(d, nullptr);
  const int n = 2100;
  Rng rng(29);
  std::vector<float> obs(size_t(n) * 64), noise(size_t(n) * 3, 0.0f), act(n * 3), logp(n), v(n);
  for (auto& x : obs) x = float(rng.normal());
  ac.act(obs.data(), n, noise.data(), true, act.data(), logp.data(), v.data());
  ac.forward(obs.data(), n, true, true);
  expect_close(act, std::vector<float>(ac.mean(), ac.mean() + size_t(n) * 3), "mean");
  expect_close(v, std::vector<float>(ac.values(), ac.values() + n), "value");
}

}  // namespace
}  // namespace tp
