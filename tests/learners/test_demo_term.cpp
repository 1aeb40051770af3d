// The demonstrator term of PPO checked against values computed by hand, outside the code.
//
// The expected numbers come from a direct transcription of the formulas of phasing.md §2.5 in a
// separate script (not from this code): advantages normalised with the n-1 standard deviation,
// r = exp(log pi - log b), l = max(-A r, -A clip(r, 1-eps, 1+eps)), Z = sum over D of
// max(r, 1-eps), L_demo = sum_D l / Z + w ln Z, L_agent = sum_agent l / |M|.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "learners/ppo_loss.h"

namespace tp {
namespace {

struct FourSamples {
  // One action dimension; samples 1 and 3 are the demonstrator's (sample 1 on the box edge).
  std::vector<double> mean{0.1, 0.5, -0.3, 0.9};
  std::vector<double> log_std{-0.5};
  std::vector<double> act{0.3, 1.0, -0.1, 0.2};
  std::vector<double> logp_b{-0.4, std::log(0.8), -0.6, std::log(0.1)};
  std::vector<double> adv{1.0, 2.0, -1.5, -0.5};
  std::vector<uint8_t> demo{0, 1, 0, 1};

  PolicyBatch<double> batch() const {
    PolicyBatch<double> b;
    b.M = 4, b.A = 1;
    b.mean = mean.data(), b.log_std = log_std.data(), b.act = act.data();
    b.logp_b = logp_b.data(), b.adv = adv.data(), b.demo = demo.data();
    return b;
  }
};

PolicyLossDef sn_clip_def() {
  PolicyLossDef d;
  d.clip = 0.2;
  d.ent_coef = 0.0;
  d.demo = DemoTerm::sn_clip;
  d.norm = IsNorm::demo_only;
  d.logz_weight = 1e-3;
  return d;
}

double loss_of(const FourSamples& s, const PolicyLossDef& d, PolicyLossStats* st = nullptr) {
  PolicyLossWork w;
  std::vector<double> dmean(4), dls(1);
  return policy_loss(s.batch(), d, w, dmean.data(), dls.data(), st);
}

TEST(DemoTermByHand, GaussianDensity) {
  FourSamples s;
  PolicyLossWork w;
  std::vector<double> dmean(4), dls(1);
  PolicyLossStats st;
  const double L = policy_loss(s.batch(), sn_clip_def(), w, dmean.data(), dls.data(), &st);
  const double r[4] = {0.9293181165501764, 0.5853295772656817, 1.1350717107625996,
                       3.379296365098408};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(w.ratio[i], r[i], 1e-12) << i;
  EXPECT_NEAR(st.z, 4.179296365098408, 1e-12);
  EXPECT_NEAR(st.demo_part, 0.23386820654139356, 1e-12);
  EXPECT_NEAR(st.agent_part, 0.20735517836075112, 1e-12);
  EXPECT_NEAR(L, 0.4412233849021447, 1e-12);
  EXPECT_EQ(st.agent, 2);
  EXPECT_EQ(st.demo, 2);
}

TEST(DemoTermByHand, ClippedLikelihoodOfAnEdgeAction) {
  FourSamples s;
  PolicyLossDef d = sn_clip_def();
  d.likelihood = DemoLikelihood::clipped;
  PolicyLossWork w;
  std::vector<double> dmean(4), dls(1);
  PolicyLossStats st;
  const double L = policy_loss(s.batch(), d, w, dmean.data(), dls.data(), &st);
  // Sample 1 sits on the edge: log P(a >= 1) = log Q((1 - 0.5) / e^-0.5).
  EXPECT_NEAR(w.logp[1], -1.5853926437166153, 1e-12);
  // Sample 3 lies inside the box: the plain density, as before.
  EXPECT_NEAR(w.logp[3], -1.0849175811771388, 1e-12);
  EXPECT_NEAR(st.demo_part, 0.32255240066712576, 1e-12);
  EXPECT_NEAR(L, 0.5299075790278769, 1e-12);
}

TEST(DemoTermByHand, InjectedRowsLeftOutOfTheDemonstratorSet) {
  FourSamples s;
  s.demo = {0, 1, 0, 2};  // sample 3 is a randomly injected action
  PolicyLossDef d = sn_clip_def();
  PolicyLossStats in_st, out_st;
  const double in_l = loss_of(s, d, &in_st);
  EXPECT_NEAR(in_l, 0.4412233849021447, 1e-12);  // in: same as flag 1
  d.injected = DemoInjected::out;
  const double out_l = loss_of(s, d, &out_st);
  EXPECT_NEAR(out_st.z, 0.8, 1e-12);  // only sample 1, max(0.585, 1 - eps)
  EXPECT_NEAR(out_st.demo_part, -0.8238683078002439, 1e-12);
  EXPECT_NEAR(out_l, -0.6165131294394928, 1e-12);
  EXPECT_EQ(out_st.demo, 1);
}

// The analytic gradient of the clipped-likelihood loss matches central differences, for edge
// actions on both sides, deep in the tail and inside the box.
TEST(DemoTermByHand, ClippedLikelihoodGradientMatchesFiniteDifferences) {
  FourSamples s;
  s.act = {0.3, 1.0, -1.0, 1.0};
  s.mean = {0.1, 0.5, -0.3, 4.0};  // sample 3: far beyond the edge it saturates
  s.demo = {0, 1, 1, 1};
  s.logp_b = {-0.4, -0.2, -0.2, -0.2};
  PolicyLossDef d = sn_clip_def();
  d.likelihood = DemoLikelihood::clipped;
  PolicyLossWork w;
  std::vector<double> dmean(4), dls(1);
  policy_loss(s.batch(), d, w, dmean.data(), dls.data(), nullptr);
  const double h = 1e-6;
  for (int i = 0; i < 4; ++i) {
    FourSamples p = s, m = s;
    p.mean[i] += h, m.mean[i] -= h;
    EXPECT_NEAR(dmean[i], (loss_of(p, d) - loss_of(m, d)) / (2 * h), 1e-6) << "mean " << i;
  }
  FourSamples p = s, m = s;
  p.log_std[0] += h, m.log_std[0] -= h;
  EXPECT_NEAR(dls[0], (loss_of(p, d) - loss_of(m, d)) / (2 * h), 1e-6);
}

TEST(ClippedLogp, TailIsStableFarBeyondTheEdge) {
  // Q(30) = 4.906e-198: erfc is near its underflow there, the asymptotic series is not.
  const ClippedLogp c = clipped_logp_dim(1.0, 1.0 - 30.0, 0.0);
  EXPECT_NEAR(c.logp, std::log(4.906713927148187e-198), 1e-6);
  EXPECT_TRUE(std::isfinite(c.dmean) && std::isfinite(c.dlog_std));
  const ClippedLogp far = clipped_logp_dim(-1.0, 50.0, 0.0);
  EXPECT_TRUE(std::isfinite(far.logp) && far.logp < -1000);
  // Agreeing with an edge action costs almost nothing once the mean is well beyond it.
  EXPECT_NEAR(clipped_logp_dim(1.0, 6.0, 0.0).logp, 0.0, 1e-6);
}

}  // namespace
}  // namespace tp
