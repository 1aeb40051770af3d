// PPO's minibatch loss head in closed form: clipped surrogate, demonstrator term, value losses.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/fields.h"
#include "learners/gaussian.h"
#include "parallel/communicator.h"

namespace tp {

// How demonstrator-controlled steps (d_t = 1) enter the policy loss (learners.md §5.3,
// phasing.md §2.5). Agent steps always use PPO-clip against their own behaviour log-prob.
//   sn_clip   the authors' term: PPO-clip on r = pi/mu, summed over D and divided by the
//             self-normaliser Z, plus w * ln Z; agent steps are averaged over |M| (default)
//   ppo_clip  r = pi/mu used like any PPO ratio; everything averaged over |M| (plain PPO on the
//             mixed stream)
//   truncated -A * min(r, rho_bar) * log pi with the weight held constant, averaged over |M|
//   ignore    demonstrator steps get no policy gradient (the "no IS term" ablation)
enum class DemoTerm { sn_clip, ppo_clip, truncated, ignore };
// Z of sn_clip: demo_only = sum over D of max(r, 1 - eps) (intended); code = that plus
// (1 - eps) per agent step (the released code's artefact); all = max(r, 1 - eps) over all of M.
enum class IsNorm { demo_only, code, all };
// half_mse  1/2 avg (V - R)^2 (default);  clipped  CleanRL/PPO2: 1/2 avg max((V-R)^2, (Vc-R)^2)
// with Vc = V_old + clamp(V - V_old, -eps, eps);  mse  SB3 default avg (V - R)^2;
// clipped_only  SB3 with clip_range_vf: avg (Vc - R)^2.
enum class ValueLoss { half_mse, clipped, mse, clipped_only };
// How log pi(a|s) of a demonstrator action is computed: the plain Gaussian density of the action,
// or the clipped-action likelihood (gaussian.h), under which an action on the box edge has the
// probability that a sample lands beyond that edge.
enum class DemoLikelihood { gaussian, clipped };
// Demonstrator rows carry flag 1 (the script's action) or 2 (a randomly injected action, tank).
// in: both form the demonstrator set D (the paper's code); out: injected rows stay in the
// trajectory (GAE, value targets) but get no policy gradient and do not enter Z.
enum class DemoInjected { in, out };
// The behaviour log-probability of a demonstrator row in the ratio: `behaviour` is the stored
// log mu (the nominal densities of phasing.md §2.2, 0 on the arm); `policy` is the agent's own
// log pi_old(a_demo|s) at the start of the update, so r = pi / pi_old starts at 1 and PPO's clip
// bounds how far one update moves the policy towards or away from a demonstrator action.
enum class DemoLogp { behaviour, policy };
// Which steps the guide term (PpoDef::guide_coef) imitates the demonstrator on.
enum class GuideOn { demo, all };
// Which labelled rows the guide term drops: none; or `advantage`, the agent's own steps whose
// advantage is positive (its action did better than the critic expected there), a V-only
// stand-in for Nair et al.'s Q-filter, so the term stops pulling back where the agent improved
// on the demonstrator.
enum class GuideFilter { none, advantage };

// Names of each enum's values in enumerator order (core/fields.h: config choices, checkpoints).
inline std::span<const char* const> field_names(DemoTerm) {
  static constexpr const char* names[] = {"sn_clip", "ppo_clip", "truncated", "ignore"};
  return names;
}
inline std::span<const char* const> field_names(IsNorm) {
  static constexpr const char* names[] = {"demo_only", "code", "all"};
  return names;
}
inline std::span<const char* const> field_names(ValueLoss) {
  static constexpr const char* names[] = {"half_mse", "clipped", "mse", "clipped_only"};
  return names;
}
inline std::span<const char* const> field_names(DemoLikelihood) {
  static constexpr const char* names[] = {"gaussian", "clipped"};
  return names;
}
inline std::span<const char* const> field_names(DemoInjected) {
  static constexpr const char* names[] = {"in", "out"};
  return names;
}
inline std::span<const char* const> field_names(DemoLogp) {
  static constexpr const char* names[] = {"behaviour", "policy"};
  return names;
}
inline std::span<const char* const> field_names(GuideOn) {
  static constexpr const char* names[] = {"demo", "all"};
  return names;
}
inline std::span<const char* const> field_names(GuideFilter) {
  static constexpr const char* names[] = {"none", "advantage"};
  return names;
}

// The loss head's options, listed once (core/fields.h): X(type, member, config key, default,
// lo, hi). They are PPO's options of the same keys (PpoDef::loss).
#define TP_POLICY_LOSS_FIELDS(X)                                                   \
  X(double, clip, "clip", 0.2, 1e-4, 10.0)                                         \
  X(double, ent_coef, "ent_coef", 0.0, -1.0, 10.0)                                 \
  X(bool, normalize_adv, "norm_adv", true, 0, 0)                                   \
  X(DemoTerm, demo, "demo_term", DemoTerm::sn_clip, 0, 0)                          \
  X(IsNorm, norm, "is_norm", IsNorm::demo_only, 0, 0)                              \
  X(double, logz_weight, "logz_weight", 1e-3, 0.0, 1e3)                            \
  X(double, rho_bar, "rho_bar", 1.0, 1e-6, 1e6)                                    \
  X(DemoLikelihood, likelihood, "demo_likelihood", DemoLikelihood::gaussian, 0, 0) \
  X(DemoInjected, injected, "demo_injected", DemoInjected::in, 0, 0)

struct PolicyLossDef {
  TP_POLICY_LOSS_FIELDS(TP_FIELD_DECLARE)
  // Not an option (nor in checkpoints): a numerical guard. |log pi - log b| is clamped here
  // before exp, so a far-off ratio gives no inf/NaN.
  double log_ratio_limit = 20.0;
};
TP_FIELD_VISITORS(PolicyLossDef, TP_POLICY_LOSS_FIELDS)

// Statistics of one minibatch (means over the samples they concern).
struct PolicyLossStats {
  double loss = 0;  // L_pi (agent part + demonstrator part), without the entropy term
  double agent_part = 0, demo_part = 0;
  double entropy = 0;
  double approx_kl = 0;  // avg over agent steps of (r - 1) - log r
  double clip_frac = 0;  // share of agent steps with |r - 1| > eps
  int agent = 0, demo = 0;
  double demo_rho_mean = 0, demo_rho_max = 0, demo_clipped = 0, demo_ess = 0, demo_logp = 0;
  double z = 0;
  int ratio_limited = 0;
};

template <class S>
struct PolicyBatch {
  int M = 0, A = 0;
  const S* mean = nullptr;        // A x M, column j = sample j
  const S* log_std = nullptr;     // A
  const S* act = nullptr;         // A x M, raw (unclipped) actions
  const S* logp_b = nullptr;      // M behaviour log-probs (log pi_old or log mu)
  const S* adv = nullptr;         // M raw advantages (normalised here, per minibatch)
  const uint8_t* demo = nullptr;  // M flags (0 agent, 1 scripted, 2 injected), null = none
  // Data-parallel: the minibatch is this rank's M rows of one spread over the communicator's
  // ranks (M rows on each); the advantage normalisation and sn_clip's Z and sum are taken over
  // all of them, and the gradients are scaled so that their mean over the ranks is the gradient
  // of the whole minibatch's loss. Null: this process's rows are the minibatch.
  Communicator* across = nullptr;
};

// Per-sample intermediates, kept so tests can compare them with hand-computed values.
struct PolicyLossWork {
  std::vector<double> logp, ratio, advn, ell, dlogp;
  void resize(int M) {
    logp.resize(M), ratio.resize(M), advn.resize(M), ell.resize(M), dlogp.resize(M);
  }
};

namespace policy_loss_steps {

// The batch and options every step of policy_loss reads.
template <class S>
struct Ctx {
  const PolicyBatch<S>& b;
  const PolicyLossDef& def;
  PolicyLossWork& w;
  Communicator* across;  // null unless the minibatch spans more than one rank
  double eps;            // the clip range
  bool has_demo;         // demonstrator rows take the demonstrator term

  bool is_demo(int i) const { return has_demo && b.demo[i] != 0; }
  // Members of the demonstrator set D of the loss (injected rows may be left out of it).
  bool in_d(int i) const {
    return b.demo[i] == 1 || (b.demo[i] == 2 && def.injected == DemoInjected::in);
  }
  // dell/dr: -A where the unclipped branch is the active one, else 0.
  double dell_dr(int i) const {
    const double r = w.ratio[i], a = w.advn[i];
    const bool active = a > 0 ? r < 1.0 + eps : (a < 0 ? r > 1.0 - eps : false);
    return active ? -a : 0.0;
  }
};

// Advantage normalisation over the whole minibatch with the n-1 std (skipped for M = 1): the
// shift and scale of advn = (adv - shift) / sd.
template <class S>
std::pair<double, double> advantage_norm(const Ctx<S>& c) {
  const int M = c.b.M;
  double mu = 0, rows = M;
  for (int i = 0; i < M; ++i) mu += double(c.b.adv[i]);
  if (c.across && c.def.normalize_adv) {
    double s[2] = {mu, rows};
    c.across->allreduce_sum(s);
    mu = s[0], rows = s[1];
  }
  mu /= rows;
  double sd = 1.0, shift = 0.0;
  if (c.def.normalize_adv && rows > 1) {
    double ss = 0;
    for (int i = 0; i < M; ++i) ss += (double(c.b.adv[i]) - mu) * (double(c.b.adv[i]) - mu);
    if (c.across) c.across->allreduce_sum(std::span<double>(&ss, 1));
    sd = std::sqrt(ss / (rows - 1)) + 1e-8;
    shift = mu;
  }
  return {shift, sd};
}

// Per sample: normalised advantage, log-likelihood, ratio (its log limited), the clipped
// surrogate ell, and in dlogp the marker -1 for a limited ratio (no gradient through it).
template <class S>
void per_sample(const Ctx<S>& c, double shift, double sd, PolicyLossStats& st) {
  const PolicyBatch<S>& b = c.b;
  PolicyLossWork& w = c.w;
  const int A = b.A;
  for (int i = 0; i < b.M; ++i) {
    w.advn[i] = (double(b.adv[i]) - shift) / sd;
    const bool clipped_lik =
        c.def.likelihood == DemoLikelihood::clipped && b.demo && b.demo[i] != 0;
    w.logp[i] = clipped_lik
                    ? clipped_logp(A, b.act + size_t(i) * A, b.mean + size_t(i) * A, b.log_std)
                    : gaussian_logp(A, b.act + size_t(i) * A, b.mean + size_t(i) * A, b.log_std);
    double d = w.logp[i] - double(b.logp_b[i]);
    const bool limited = std::abs(d) > c.def.log_ratio_limit;
    if (limited) {
      d = std::clamp(d, -c.def.log_ratio_limit, c.def.log_ratio_limit);
      ++st.ratio_limited;
    }
    w.ratio[i] = std::exp(d);
    const double r = w.ratio[i], a = w.advn[i];
    const double rc = std::clamp(r, 1.0 - c.eps, 1.0 + c.eps);
    w.ell[i] = std::max(-a * r, -a * rc);
    w.dlogp[i] = limited ? -1.0 : 0.0;
  }
}

// Agent steps (and, for ppo_clip, every step): plain PPO-clip averaged over |M|; fills their
// dL/dlogp and clears every other row's.
template <class S>
void agent_term(const Ctx<S>& c, PolicyLossStats& st) {
  const int M = c.b.M;
  PolicyLossWork& w = c.w;
  double agent_sum = 0;
  for (int i = 0; i < M; ++i) {
    if (c.is_demo(i)) continue;
    agent_sum += w.ell[i];
    const double r = w.ratio[i];
    st.approx_kl += (r - 1.0) - std::log(r);
    st.clip_frac += std::abs(r - 1.0) > c.eps ? 1.0 : 0.0;
    ++st.agent;
  }
  st.agent_part = agent_sum / M;
  if (st.agent > 0) st.approx_kl /= st.agent, st.clip_frac /= st.agent;
  std::vector<double>& g = w.dlogp;
  for (int i = 0; i < M; ++i) {
    const bool limited = g[i] < 0;
    g[i] = 0.0;
    if (limited || c.is_demo(i)) continue;
    g[i] = c.dell_dr(i) / M * w.ratio[i];
  }
}

// Demonstrator steps: the importance weights' statistics over D and, for `truncated`, its term
// and gradients. Returns |D| on this rank.
template <class S>
int demo_statistics(const Ctx<S>& c, PolicyLossStats& st) {
  const int M = c.b.M;
  const PolicyLossDef& def = c.def;
  PolicyLossWork& w = c.w;
  int nd = 0;
  if (c.has_demo) {
    for (int i = 0; i < M; ++i) nd += c.in_d(i);
    st.demo = nd;
  }
  if (nd == 0) return 0;
  double sw = 0, sw2 = 0, rho_sum = 0, lp_sum = 0;
  for (int i = 0; i < M; ++i) {
    if (!c.in_d(i)) continue;
    const double r = w.ratio[i];
    rho_sum += r;
    lp_sum += w.logp[i];
    st.demo_rho_max = std::max(st.demo_rho_max, r);
    double wt =
        def.demo == DemoTerm::truncated ? std::min(r, def.rho_bar) : std::max(r, 1.0 - c.eps);
    if (def.demo == DemoTerm::truncated) {
      st.demo_clipped += r > def.rho_bar ? 1.0 : 0.0;
    } else {
      st.demo_clipped += std::abs(r - 1.0) > c.eps ? 1.0 : 0.0;
    }
    sw += wt;
    sw2 += wt * wt;
  }
  st.demo_rho_mean = rho_sum / nd;
  st.demo_clipped /= nd;
  st.demo_logp = lp_sum / nd;
  st.demo_ess = sw2 > 0 ? sw * sw / sw2 : 0.0;
  if (def.demo == DemoTerm::truncated) {
    double sum = 0;
    for (int i = 0; i < M; ++i) {
      if (!c.in_d(i)) continue;
      const double cr = std::min(w.ratio[i], def.rho_bar);
      sum += -w.advn[i] * cr * w.logp[i];
      w.dlogp[i] = -w.advn[i] * cr / M;
    }
    st.demo_part = sum / M;
  }
  return nd;
}

// sn_clip's self-normalised term: Z and the sum run over the whole minibatch's D, on every rank
// (a rank without demonstrator rows still takes part in the sums).
template <class S>
void sn_clip_term(const Ctx<S>& c, int nd, PolicyLossStats& st) {
  const PolicyBatch<S>& b = c.b;
  const PolicyLossDef& def = c.def;
  PolicyLossWork& w = c.w;
  const int M = b.M;
  const double eps = c.eps;
  double z = 0, sum = 0, nd_all = nd;
  for (int i = 0; i < M; ++i) {
    const bool d = c.in_d(i);
    if (d) sum += w.ell[i];
    if (d || (def.norm == IsNorm::all && b.demo[i] == 0)) z += std::max(w.ratio[i], 1.0 - eps);
  }
  if (def.norm == IsNorm::code) z += (1.0 - eps) * (M - nd);
  if (c.across) {
    double s[3] = {z, sum, double(nd)};
    c.across->allreduce_sum(s);
    z = s[0], sum = s[1], nd_all = s[2];
  }
  if (!(nd_all > 0)) return;
  const double ranks = c.across ? c.across->size() : 1;
  st.z = z;
  st.demo_part = sum / z + def.logz_weight * std::log(z);
  const double dz = def.logz_weight / z - sum / (z * z);  // dL_demo/dZ
  for (int i = 0; i < M; ++i) {
    const bool d = c.in_d(i);
    const bool in_z = d || (def.norm == IsNorm::all && b.demo[i] == 0);
    if (!in_z) continue;
    const double r = w.ratio[i];
    if (std::abs(w.logp[i] - double(b.logp_b[i])) > def.log_ratio_limit) continue;
    double gr = in_z && r > 1.0 - eps ? dz : 0.0;
    if (d) gr += c.dell_dr(i) / z;
    // Across ranks the term is not a mean over rows: undo the ranks' averaging.
    w.dlogp[i] += c.across ? gr * r * ranks : gr * r;
  }
}

// Back to the Gaussian's parameters: dlogp/dmean_j = z_j / sigma_j, dlogp/dlog_std_j = z_j^2 - 1
// (the clipped likelihood's own derivatives on its rows), the entropy bonus on log_std.
template <class S>
void gaussian_grads(const Ctx<S>& c, S* dmean, S* dlog_std) {
  const PolicyBatch<S>& b = c.b;
  const std::vector<double>& g = c.w.dlogp;
  const int M = b.M, A = b.A;
  for (int j = 0; j < A; ++j) {
    const double inv_sigma = std::exp(-double(b.log_std[j]));
    double gls = 0;
    for (int i = 0; i < M; ++i) {
      const size_t k = size_t(i) * A + j;
      if (c.def.likelihood == DemoLikelihood::clipped && b.demo && b.demo[i] != 0) {
        const ClippedLogp cl =
            clipped_logp_dim(double(b.act[k]), double(b.mean[k]), double(b.log_std[j]));
        dmean[k] = S(g[i] * cl.dmean);
        gls += g[i] * cl.dlog_std;
        continue;
      }
      const double z = (double(b.act[k]) - double(b.mean[k])) * inv_sigma;
      dmean[k] = S(g[i] * z * inv_sigma);
      gls += g[i] * (z * z - 1.0);
    }
    dlog_std[j] = S(gls - c.def.ent_coef);
  }
}

}  // namespace policy_loss_steps

// Returns L_pi - ent_coef * H. Writes dmean (A x M) and dlog_std (A) of that quantity.
template <class S>
double policy_loss(const PolicyBatch<S>& b, const PolicyLossDef& def, PolicyLossWork& w, S* dmean,
                   S* dlog_std, PolicyLossStats* stats) {
  using namespace policy_loss_steps;
  w.resize(b.M);
  PolicyLossStats st;
  Communicator* const across = b.across && b.across->size() > 1 ? b.across : nullptr;
  const Ctx<S> c{b, def, w, across, def.clip, b.demo != nullptr && def.demo != DemoTerm::ppo_clip};
  const auto [shift, sd] = advantage_norm(c);
  per_sample(c, shift, sd, st);
  agent_term(c, st);
  const int nd = demo_statistics(c, st);
  if (c.has_demo && def.demo == DemoTerm::sn_clip && (nd > 0 || across)) sn_clip_term(c, nd, st);
  st.loss = st.agent_part + st.demo_part;
  st.entropy = gaussian_entropy(b.A, b.log_std);
  gaussian_grads(c, dmean, dlog_std);
  if (stats) *stats = st;
  return st.loss - def.ent_coef * st.entropy;
}

// Returns the value loss L_v (without vf_coef) and writes dv = vf_coef * dL_v/dV.
template <class S>
double value_loss(int M, const S* v, const S* v_old, const S* ret, ValueLoss kind, double clip,
                  double vf_coef, S* dv) {
  double sum = 0;
  for (int i = 0; i < M; ++i) {
    const double V = v[i], R = ret[i], Vo = v_old[i];
    const double u = V - R;
    const double dvo = V - Vo;
    const bool clamped = dvo < -clip || dvo > clip;
    const double c = Vo + std::clamp(dvo, -clip, clip) - R;
    double l = 0, g = 0;
    switch (kind) {
      case ValueLoss::half_mse:
        l = 0.5 * u * u, g = u;
        break;
      case ValueLoss::mse:
        l = u * u, g = 2.0 * u;
        break;
      case ValueLoss::clipped:
        if (u * u >= c * c) {
          l = 0.5 * u * u, g = u;
        } else {
          l = 0.5 * c * c, g = clamped ? 0.0 : c;
        }
        break;
      case ValueLoss::clipped_only:
        l = c * c, g = clamped ? 0.0 : 2.0 * c;
        break;
    }
    sum += l;
    dv[i] = S(vf_coef * g / M);
  }
  return sum / M;
}

// Behaviour cloning. mse: avg_i ||mean_i - a_i||^2 (log-std untouched); nll: -avg_i log
// pi(a_i|s_i).
// nll_clipped: -avg_i log of the clipped-action likelihood (edge actions as tail probabilities),
// so the mean may move beyond an edge the demonstrator saturates and sigma fits the rest.
enum class BcLoss { mse, nll, nll_clipped };
inline std::span<const char* const> field_names(BcLoss) {
  static constexpr const char* names[] = {"mse", "nll", "nll_clipped"};
  return names;
}
template <class S>
double bc_loss(int M, int A, const S* mean, const S* log_std, const S* act, BcLoss kind, S* dmean,
               S* dlog_std) {
  double sum = 0;
  if (kind == BcLoss::mse) {
    for (size_t k = 0; k < size_t(M) * A; ++k) {
      const double e = double(mean[k]) - double(act[k]);
      sum += e * e;
      dmean[k] = S(2.0 * e / M);
    }
    for (int j = 0; j < A; ++j) dlog_std[j] = S(0);
    return sum / M;
  }
  if (kind == BcLoss::nll_clipped) {
    for (int j = 0; j < A; ++j) {
      double gls = 0;
      for (int i = 0; i < M; ++i) {
        const size_t k = size_t(i) * A + j;
        const ClippedLogp c = clipped_logp_dim(double(act[k]), double(mean[k]), double(log_std[j]));
        sum -= c.logp;
        dmean[k] = S(-c.dmean / M);
        gls -= c.dlog_std / M;
      }
      dlog_std[j] = S(gls);
    }
    return sum / M;
  }
  for (int i = 0; i < M; ++i)
    sum -= gaussian_logp(A, act + size_t(i) * A, mean + size_t(i) * A, log_std);
  for (int j = 0; j < A; ++j) {
    const double inv_sigma = std::exp(-double(log_std[j]));
    double gls = 0;
    for (int i = 0; i < M; ++i) {
      const size_t k = size_t(i) * A + j;
      const double z = (double(act[k]) - double(mean[k])) * inv_sigma;
      dmean[k] = S(-z * inv_sigma / M);
      gls -= (z * z - 1.0) / M;
    }
    dlog_std[j] = S(gls);
  }
  return sum / M;
}

}  // namespace tp
