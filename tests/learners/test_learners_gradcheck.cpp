// Finite-difference gradient checks in double for every layer type and loss (learners.md §10.1).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "core/rng.h"
#include "learners/actor_critic.h"
#include "learners/mlp.h"
#include "learners/ppo_loss.h"

namespace tp {
namespace {

// The actor-critic of learners/actor_critic.h composed from Mlp<double> with the same canonical
// parameter layout, so gradients can be checked in double and the float class compared with it.
struct DoubleNet {
  bool shared;
  int od, A;
  Mlp<double> actor, critic, trunk, mhead, vhead;
  size_t off[4] = {0, 0, 0, 0};  // separate: actor, critic, log_std; shared: trunk, mh, vh, ls
  size_t n_params = 0;
  std::vector<double> mean, value, dtrunk, dtv, dx2;

  DoubleNet(bool shared_, int od_, std::vector<int> hidden, int A_, Activation act)
      : shared(shared_), od(od_), A(A_) {
    if (!shared) {
      actor = Mlp<double>(MlpShape{od, hidden, A, act, false});
      critic = Mlp<double>(MlpShape{od, hidden, 1, act, false});
      off[1] = actor.shape().param_count();
      off[2] = off[1] + critic.shape().param_count();
      n_params = off[2] + A;
    } else {
      std::vector<int> inner(hidden.begin(), hidden.end() - 1);
      const int H = hidden.back();
      trunk = Mlp<double>(MlpShape{od, inner, H, act, true});
      mhead = Mlp<double>(MlpShape{H, {}, A, act, false});
      vhead = Mlp<double>(MlpShape{H, {}, 1, act, false});
      off[1] = trunk.shape().param_count();
      off[2] = off[1] + mhead.shape().param_count();
      off[3] = off[2] + vhead.shape().param_count();
      n_params = off[3] + A;
    }
  }
  size_t log_std_off() const { return shared ? off[3] : off[2]; }

  void forward(const double* p, const double* x, int M) {
    mean.resize(size_t(M) * A);
    value.resize(M);
    if (!shared) {
      actor.forward(p + off[0], x, M);
      critic.forward(p + off[1], x, M);
      std::copy(actor.output(), actor.output() + size_t(M) * A, mean.begin());
      std::copy(critic.output(), critic.output() + M, value.begin());
    } else {
      trunk.forward(p + off[0], x, M);
      mhead.forward(p + off[1], trunk.output(), M);
      vhead.forward(p + off[2], trunk.output(), M);
      std::copy(mhead.output(), mhead.output() + size_t(M) * A, mean.begin());
      std::copy(vhead.output(), vhead.output() + M, value.begin());
    }
  }
  // dmean, dvalue consumed. g: full gradient (log-std part left untouched). dx may be null.
  void backward(const double* p, double* g, const double* x, int M, double* dmean, double* dvalue,
                double* dx) {
    if (!shared) {
      actor.backward(p + off[0], g + off[0], x, M, dmean, dx);
      dx2.resize(size_t(od) * M);
      critic.backward(p + off[1], g + off[1], x, M, dvalue, dx ? dx2.data() : nullptr);
      if (dx)
        for (size_t k = 0; k < dx2.size(); ++k) dx[k] += dx2[k];
    } else {
      const int H = trunk.shape().out;
      dtrunk.resize(size_t(H) * M);
      dtv.resize(size_t(H) * M);
      mhead.backward(p + off[1], g + off[1], trunk.output(), M, dmean, dtrunk.data());
      vhead.backward(p + off[2], g + off[2], trunk.output(), M, dvalue, dtv.data());
      for (size_t k = 0; k < dtrunk.size(); ++k) dtrunk[k] += dtv[k];
      trunk.backward(p + off[0], g + off[0], x, M, dtrunk.data(), dx);
    }
  }
};

double rel_err(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0, na = 0, nb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    d += (a[i] - b[i]) * (a[i] - b[i]);
    na += a[i] * a[i];
    nb += b[i] * b[i];
  }
  return std::sqrt(d) / std::max({std::sqrt(na), std::sqrt(nb), 1e-12});
}

// Central differences of f over every entry of v.
std::vector<double> fd(std::vector<double>& v, const std::function<double()>& f) {
  std::vector<double> g(v.size());
  const double h = 1e-6;
  for (size_t i = 0; i < v.size(); ++i) {
    const double keep = v[i];
    v[i] = keep + h;
    const double lp = f();
    v[i] = keep - h;
    const double lm = f();
    v[i] = keep;
    g[i] = (lp - lm) / (2 * h);
  }
  return g;
}

struct Fixture {
  int M = 12, od = 5, A = 3;
  DoubleNet net;
  std::vector<double> theta, x, act, logp_b, adv, v_old, ret;
  std::vector<uint8_t> demo;
  Fixture(bool shared, Activation a) : net(shared, 5, {7, 7}, 3, a) {
    Rng rng(shared ? 17 : 19);
    theta.resize(net.n_params);
    for (auto& t : theta) t = 0.4 * rng.normal();
    for (size_t j = 0; j < size_t(A); ++j) theta[net.log_std_off() + j] = -0.3 + 0.2 * j;
    x.resize(size_t(od) * M);
    for (auto& v : x) v = rng.normal();
    act.resize(size_t(A) * M);
    for (auto& v : act) v = rng.normal();
    adv.resize(M);
    for (int i = 0; i < M; ++i) adv[i] = (i % 2 ? 1.0 : -1.0) * (0.5 + 0.2 * i);
    demo.assign(M, 0);
    for (int i = 0; i < M; i += 3) demo[i] = 1;
    // The truncated variant holds its weight constant, so it has its own check below.
    // Behaviour log-probs at offsets -0.5 / 0 / +0.5 from the current ones: every ratio sits
    // well inside one branch of the clip (and of max(r, 1 - eps)), away from the kinks.
    net.forward(theta.data(), x.data(), M);
    logp_b.resize(M);
    v_old.resize(M);
    ret.resize(M);
    const double offs[3] = {-0.5, 0.0, 0.5};
    for (int i = 0; i < M; ++i) {
      logp_b[i] = gaussian_logp(A, &act[size_t(i) * A], &net.mean[size_t(i) * A],
                                &theta[net.log_std_off()]) +
                  offs[(i / 2) % 3];
      v_old[i] = net.value[i] + offs[i % 3];
      ret[i] = net.value[i] + (i % 2 ? 0.9 : -0.7);
    }
  }

  // Total loss and its analytic gradient w.r.t. theta and x.
  double loss(const PolicyLossDef& pd, ValueLoss vl, bool with_demo, std::vector<double>* g,
              std::vector<double>* gx) {
    net.forward(theta.data(), x.data(), M);
    PolicyBatch<double> b{M,
                          A,
                          net.mean.data(),
                          &theta[net.log_std_off()],
                          act.data(),
                          logp_b.data(),
                          adv.data(),
                          with_demo ? demo.data() : nullptr};
    PolicyLossWork w;
    std::vector<double> dmean(size_t(A) * M), dls(A), dv(M);
    const double lp = policy_loss(b, pd, w, dmean.data(), dls.data(), nullptr);
    const double lv =
        value_loss(M, net.value.data(), v_old.data(), ret.data(), vl, pd.clip, 0.5, dv.data());
    if (g) {
      g->assign(net.n_params, 0.0);
      std::vector<double> dx(size_t(od) * M, 0.0);
      net.backward(theta.data(), g->data(), x.data(), M, dmean.data(), dv.data(), dx.data());
      for (int j = 0; j < A; ++j) (*g)[net.log_std_off() + j] = dls[j];
      if (gx) *gx = dx;
    }
    return lp + 0.5 * lv;
  }

  double bc(BcLoss kind, std::vector<double>* g) {
    net.forward(theta.data(), x.data(), M);
    std::vector<double> dmean(size_t(A) * M), dls(A), dv(M, 0.0);
    const double l = bc_loss(M, A, net.mean.data(), &theta[net.log_std_off()], act.data(), kind,
                             dmean.data(), dls.data());
    if (g) {
      g->assign(net.n_params, 0.0);
      net.backward(theta.data(), g->data(), x.data(), M, dmean.data(), dv.data(), nullptr);
      for (int j = 0; j < A; ++j) (*g)[net.log_std_off() + j] = dls[j];
    }
    return l;
  }
};

class GradCheck : public ::testing::TestWithParam<std::tuple<bool, Activation>> {};

TEST_P(GradCheck, PpoTotalLossEveryValueVariant) {
  auto [shared, act] = GetParam();
  Fixture f(shared, act);
  for (ValueLoss vl :
       {ValueLoss::half_mse, ValueLoss::clipped, ValueLoss::mse, ValueLoss::clipped_only}) {
    PolicyLossDef pd;
    pd.clip = 0.2;
    pd.ent_coef = 0.01;
    pd.demo = DemoTerm::ppo_clip;
    std::vector<double> g, gx;
    f.loss(pd, vl, false, &g, &gx);
    const auto num = fd(f.theta, [&] { return f.loss(pd, vl, false, nullptr, nullptr); });
    EXPECT_LT(rel_err(g, num), 1e-6) << enum_name(vl);
    const auto numx = fd(f.x, [&] { return f.loss(pd, vl, false, nullptr, nullptr); });
    EXPECT_LT(rel_err(gx, numx), 1e-6) << enum_name(vl) << " (input)";
  }
}

TEST_P(GradCheck, DemonstratorTermVariants) {
  auto [shared, act] = GetParam();
  Fixture f(shared, act);
  struct V {
    DemoTerm t;
    IsNorm n;
  };
  for (V v : {V{DemoTerm::sn_clip, IsNorm::demo_only}, V{DemoTerm::sn_clip, IsNorm::code},
              V{DemoTerm::sn_clip, IsNorm::all}, V{DemoTerm::ignore, IsNorm::demo_only},
              V{DemoTerm::ppo_clip, IsNorm::demo_only}}) {
    PolicyLossDef pd;
    pd.clip = 0.2;
    pd.ent_coef = 0.005;
    pd.demo = v.t;
    pd.norm = v.n;
    pd.logz_weight = 0.05;  // large enough that the ln Z part is visible in the check
    pd.rho_bar = 1.2;
    std::vector<double> g;
    f.loss(pd, ValueLoss::clipped, true, &g, nullptr);
    const auto num =
        fd(f.theta, [&] { return f.loss(pd, ValueLoss::clipped, true, nullptr, nullptr); });
    EXPECT_LT(rel_err(g, num), 1e-6) << enum_name(v.t) << "/" << enum_name(v.n);
  }
}

TEST_P(GradCheck, BehaviourCloningMseAndNll) {
  auto [shared, act] = GetParam();
  Fixture f(shared, act);
  for (BcLoss k : {BcLoss::mse, BcLoss::nll}) {
    std::vector<double> g;
    f.bc(k, &g);
    const auto num = fd(f.theta, [&] { return f.bc(k, nullptr); });
    EXPECT_LT(rel_err(g, num), 1e-6) << (k == BcLoss::mse ? "mse" : "nll");
  }
}

INSTANTIATE_TEST_SUITE_P(Topologies, GradCheck,
                         ::testing::Values(std::tuple{false, Activation::tanh},
                                           std::tuple{true, Activation::tanh},
                                           std::tuple{false, Activation::relu},
                                           std::tuple{true, Activation::relu}));

TEST(GradCheck, TruncatedTermHasFrozenWeights) {
  // -A * min(r, rho_bar) * log pi, with the weight constant: the gradient w.r.t. log pi of
  // demo sample i is -A_i * c_i / M. Check it against finite differences on the mean directly.
  const int M = 4, A = 1;
  std::vector<double> mu{0.1, -0.2, 0.3, 0.0}, act{0.5, -0.5, 0.0, 0.2},
      lpb{-1.5, -0.5, -1.0, -0.8}, adv{1.0, -2.0, 0.5, 1.5}, ls{-0.2};
  std::vector<uint8_t> demo{1, 1, 0, 1};
  PolicyLossDef d;
  d.demo = DemoTerm::truncated;
  d.rho_bar = 1.0;
  d.normalize_adv = false;
  PolicyLossWork w;
  std::vector<double> g(M), gls(A);
  PolicyBatch<double> b{M,          A,          mu.data(),  ls.data(),
                        act.data(), lpb.data(), adv.data(), demo.data()};
  policy_loss(b, d, w, g.data(), gls.data(), nullptr);
  std::vector<double> c(M);
  for (int i = 0; i < M; ++i) c[i] = std::min(w.ratio[i], 1.0);
  auto frozen = [&] {
    double s = 0;
    PolicyBatch<double> bb = b;
    PolicyLossWork ww;
    std::vector<double> gg(M), gl(A);
    PolicyLossDef dd = d;
    dd.demo = DemoTerm::ignore;  // the agent part, exactly as in the checked loss
    s += policy_loss(bb, dd, ww, gg.data(), gl.data(), nullptr);
    for (int i = 0; i < M; ++i)
      if (demo[i]) s += -adv[i] * c[i] * gaussian_logp(A, &act[i], &mu[i], ls.data()) / M;
    return s;
  };
  const auto num = fd(mu, frozen);
  EXPECT_LT(rel_err(g, num), 1e-6);
}

// The float actor-critic (both topologies, two lanes) against the double composition.
TEST(ActorCriticFloat, MatchesDoubleCompositionForwardAndBackward) {
  for (bool shared : {false, true}) {
    ActorCriticDef d;
    d.obs_dim = 5;
    d.act_dim = 3;
    d.hidden = {16, 16};
    d.shared = shared;
    d.normalize_obs = false;
    d.seed = 9;
    ThreadPool pool(2);
    ActorCritic ac(d, &pool);
    DoubleNet net(shared, 5, {16, 16}, 3, Activation::tanh);
    ASSERT_EQ(net.n_params, ac.params().size());
    std::vector<double> theta(ac.params().begin(), ac.params().end());
    const int M = 100;  // >= 64: the shared topology uses two column lanes
    Rng rng(2);
    std::vector<float> xf(5 * M), dmf(3 * M), dvf(M);
    for (auto& v : xf) v = float(rng.normal());
    for (auto& v : dmf) v = float(rng.normal());
    for (auto& v : dvf) v = float(rng.normal());
    std::vector<double> xd(xf.begin(), xf.end()), dmd(dmf.begin(), dmf.end()),
        dvd(dvf.begin(), dvf.end());
    ac.forward(xf.data(), M);
    net.forward(theta.data(), xd.data(), M);
    for (int k = 0; k < 3 * M; ++k) EXPECT_NEAR(ac.mean()[k], net.mean[k], 1e-5);
    for (int k = 0; k < M; ++k) EXPECT_NEAR(ac.values()[k], net.value[k], 1e-5);
    ac.backward(xf.data(), M, dmf.data(), dvf.data());
    std::vector<double> g(net.n_params, 0.0);
    net.backward(theta.data(), g.data(), xd.data(), M, dmd.data(), dvd.data(), nullptr);
    std::vector<double> gf(ac.grads().begin(), ac.grads().begin() + ac.log_std_offset());
    g.resize(ac.log_std_offset());
    EXPECT_LT(rel_err(gf, g), 1e-5) << (shared ? "shared" : "separate");
  }
}

}  // namespace
}  // namespace tp
