// AIRL (Fu et al. 2018): a state-only discriminator whose output becomes the dense reward R_d.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "batch/policy.h"
#include "batch/reward_mixer.h"
#include "batch/rollout.h"
#include "batch/thread_pool.h"
#include "core/config.h"
#include "core/fields.h"
#include "core/rng.h"
#include "learners/adam.h"
#include "learners/expert_buffer.h"
#include "learners/mlp.h"
#include "learners/normalizer.h"
#include "learners/reward_hook.h"
#include "parallel/communicator.h"

namespace tp {

// Numerically stable softplus(x) = log(1 + e^x); -log sigmoid(x) = softplus(-x).
inline double softplus(double x) {
  return std::max(x, 0.0) + std::log1p(std::exp(-std::fabs(x)));
}
inline double sigmoid(double x) {
  if (x >= 0) return 1.0 / (1.0 + std::exp(-x));
  const double e = std::exp(x);
  return e / (1.0 + e);
}

// f(s, s') = g(s) + gamma (1 - done) h(s') - h(s), logit = f - log pi(a|s), D = sigmoid(logit).
// g and h are scalar-output MLPs over the (normalised) state; done is termination only, so a
// terminal state's potential is 0 and a truncated episode's s' keeps its potential.
// Parameters: one flat vector, g's layers then h's layers (each layer W then b, as MlpShape).
// Templated on the scalar so the gradient check runs in double.
// Buffers handed to Eigen products are aligned to Eigen's packet size: vectorised reductions
// peel a start that depends on the address, so an unaligned std::vector could give another
// summation order (last-bit differences) in a reloaded copy. Aligned, a reloaded discriminator
// computes bit-identical updates.
template <class S>
using AlignedVector = std::vector<S, Eigen::aligned_allocator<S>>;

template <class S>
class AirlDiscriminator {
 public:
  AirlDiscriminator() = default;
  AirlDiscriminator(int obs_dim, const std::vector<int>& hidden, double gamma,
                    Precision precision = Precision::fp32)
      : obs_dim_(obs_dim),
        gamma_(gamma),
        g_(MlpShape{obs_dim, hidden, 1, Activation::relu, false}, precision),
        h_(MlpShape{obs_dim, hidden, 1, Activation::relu, false}, precision),
        params_(g_.shape().param_count() + h_.shape().param_count(), S(0)),
        grads_(params_.size(), S(0)) {}

  int obs_dim() const { return obs_dim_; }
  double gamma() const { return gamma_; }
  size_t g_offset() const { return 0; }
  size_t h_offset() const { return g_.shape().param_count(); }
  AlignedVector<S>& params() { return params_; }
  const AlignedVector<S>& params() const { return params_; }
  AlignedVector<S>& grads() { return grads_; }
  const AlignedVector<S>& grads() const { return grads_; }

  // PyTorch's Linear default: weights and biases uniform in +-1/sqrt(fan_in).
  void init(uint64_t seed) {
    Rng rng = Rng::stream(seed, 0x414952, 0x494E4954);
    for (const Mlp<S>* net : {&g_, &h_}) {
      const MlpShape& sh = net->shape();
      S* p = params_.data() + (net == &g_ ? g_offset() : h_offset());
      for (int l = 0; l < sh.layers(); ++l) {
        const double bound = 1.0 / std::sqrt(double(sh.layer_in(l)));
        const size_t n = size_t(sh.layer_out(l)) * (sh.layer_in(l) + 1);  // W then b
        S* w = p + sh.weight_offset(l);
        for (size_t k = 0; k < n; ++k) w[k] = S(rng.uniform(-bound, bound));
      }
    }
  }

  // s, s2: M x obs_dim row-major (normalised); done: M termination flags; logp: M log pi(a|s).
  // Afterwards f() and logit() hold M values each.
  void forward(const S* s, const S* s2, const uint8_t* done, const S* logp, int M) {
    const size_t od = size_t(obs_dim_);
    if (hin_.size() < 2 * od * M) hin_.resize(2 * od * M);
    std::copy(s, s + od * M, hin_.begin());
    std::copy(s2, s2 + od * M, hin_.begin() + od * M);
    g_.forward(params_.data() + g_offset(), hin_.data(), M);
    h_.forward(params_.data() + h_offset(), hin_.data(), 2 * M);  // h(s) and h(s') in one pass
    flops_ += (g_.shape().forward_flops() + 2.0 * h_.shape().forward_flops()) * M;
    f_.resize(M);
    logit_.resize(M);
    const S* g = g_.output();
    const S* h = h_.output();
    for (int j = 0; j < M; ++j) {
      const S keep = done[j] ? S(0) : S(gamma_);
      f_[j] = g[j] + keep * h[M + j] - h[j];
      logit_[j] = f_[j] - logp[j];
    }
  }
  const S* f() const { return f_.data(); }
  const S* logit() const { return logit_.data(); }
  // Last forward's g(s), h(s), h(s').
  S g_out(int j) const { return g_.output()[j]; }
  S h_out(int j) const { return h_.output()[j]; }
  S h_next_out(int j) const { return h_.output()[size_t(f_.size()) + j]; }

  // Binary cross-entropy on the last forward's logits with labels (expert 1, policy 0):
  //   loss = - mean_expert log sigmoid(logit) - mean_policy log sigmoid(-logit)
  // Writes dloss/dparams into grads() (log pi is an input: nothing flows into the policy).
  // The per-sample weights default to 1 / (count of that label); a part of a larger batch passes
  // the whole batch's weights instead. `smooth` > 0 trains on soft targets (expert 1 - smooth,
  // policy smooth), which bounds the optimal logit at log((1 - smooth) / smooth) instead of
  // letting it run off to infinity once the two sides separate.
  double loss_and_grad(const uint8_t* done, const uint8_t* label, int M, double w_exp = -1,
                       double w_pol = -1, double smooth = 0.0) {
    if (w_exp < 0 || w_pol < 0) {
      int n_exp = 0;
      for (int j = 0; j < M; ++j) n_exp += label[j] ? 1 : 0;
      const int n_pol = M - n_exp;
      w_exp = n_exp ? 1.0 / n_exp : 0.0;
      w_pol = n_pol ? 1.0 / n_pol : 0.0;
    }
    dl_.resize(M);
    double loss = 0.0;
    for (int j = 0; j < M; ++j)
      loss += bce(double(logit_[j]), label[j] != 0, label[j] ? w_exp : w_pol, smooth, &dl_[j]);
    backward_dlogit(done, dl_.data(), M);
    return loss;
  }

  // One sample's weighted BCE at logit x; *dl receives its derivative in x.
  static double bce(double x, bool expert, double w, double smooth, double* dl) {
    const double y = expert ? 1.0 - smooth : smooth;
    // y softplus(-x) + (1 - y) softplus(x), written so that smooth = 0 is the plain BCE exactly.
    const double l_hit = expert ? softplus(-x) : softplus(x);
    const double l_miss = expert ? softplus(x) : softplus(-x);
    *dl = w * (sigmoid(x) - y);
    return w * (smooth > 0 ? (1.0 - smooth) * l_hit + smooth * l_miss : l_hit);
  }

  // Writes into grads() the gradient of sum_j dl[j] * logit_j through the last forward.
  void backward_dlogit(const uint8_t* done, const double* dl, int M) {
    dg_.resize(M);
    dh_.resize(2 * size_t(M));
    for (int j = 0; j < M; ++j) {
      dg_[j] = S(dl[j]);
      dh_[j] = S(-dl[j]);
      dh_[M + j] = done[j] ? S(0) : S(gamma_ * dl[j]);
    }
    g_.backward(params_.data() + g_offset(), grads_.data() + g_offset(), hin_.data(), M, dg_.data(),
                nullptr);
    h_.backward(params_.data() + h_offset(), grads_.data() + h_offset(), hin_.data(), 2 * M,
                dh_.data(), nullptr);
    flops_ += (g_.shape().backward_flops(false) + 2.0 * h_.shape().backward_flops(false)) * M;
  }

  // Matrix-multiply FLOPs of every forward and backward so far (the benchmarks' work count).
  double flops() const { return flops_; }

 private:
  int obs_dim_ = 0;
  double gamma_ = 0.99;
  Mlp<S> g_, h_;
  AlignedVector<S> params_, grads_, hin_, dg_, dh_;
  std::vector<S> f_, logit_;
  std::vector<double> dl_;
  double flops_ = 0;
};

enum class DenseForm { softplus, logit, f };

// R_d from a logit: softplus(logit) = -log(1 - D) >= 0 (the authors' arm code), or the logit
// itself, log D - log(1 - D) = f - log pi (Fu et al.); then multiplied by dense_scale.
inline double dense_reward(DenseForm form, double logit, double scale) {
  return scale * (form == DenseForm::softplus ? softplus(logit) : logit);
}
// Any form: `f` is the shaped state-only reward g(s) + gamma h(s') - h(s) without -log pi, so
// it does not pay the agent for the noise it happened to sample (imitation's training reward).
inline double dense_reward(DenseForm form, double f, double logit, double scale) {
  return form == DenseForm::f ? scale * f : dense_reward(form, logit, scale);
}

// Running normalisation of R_d before dense_scale: none, or (R_d - mean) / std with statistics
// merged from every rollout's R_d (the scale of a saturating discriminator's output shrinks by
// orders of magnitude; normalised, what is left of its ranking still reaches the learner).
enum class DenseNorm { none, running };

// Area under the ROC curve of a score separating `pos` from `neg`: P(pos > neg) + P(tie) / 2.
double ranking_auc(const double* pos, int64_t n_pos, const double* neg, int64_t n_neg);

// How R_d enters the reward (batch/reward_mixer.h): constant (V1) | random (V2).
enum class RewardMix { constant, random };
inline std::span<const char* const> field_names(RewardMix) {
  static constexpr const char* names[] = {"constant", "random"};
  return names;
}
inline std::span<const char* const> field_names(DenseForm) {
  static constexpr const char* names[] = {"softplus", "logit", "f"};
  return names;
}
inline std::span<const char* const> field_names(DenseNorm) {
  static constexpr const char* names[] = {"none", "running"};
  return names;
}

// AIRL's options, listed once (core/fields.h): X(type, member, config key, default, lo, hi).
// The list drives the struct, read_airl_def, the state's definition record and airl:config().
// Read by hand beside it, hence no config key: the sizes (from the env). `hidden` is a list of
// whole layer widths.
//   n_envs           instances per rollout (the random mixer keeps one stream per instance)
//   gamma            the RL discount (0.99 tank, 0.98 arm)
//   batch            transitions per side per discriminator step
//   steps_per_update discriminator steps per rollout
//   dense_scale      R_d multiplier to match the target reward's scale (recorded)
//   normalize_obs    statistics fitted once on the demonstrations, then frozen
// Stabilisers against a discriminator that wins outright; all off by default:
//   label_smoothing  soft targets 1 - ls (expert) and ls (policy)
//   input_noise      std of Gaussian noise on the normalised s, s' of both sides
//   skip_above       skip a step's update while its batch accuracy (mean of the two sides,
//                    before the update) is >= this; 0 never skips
//   update_every     train on every k-th rollout only (ratio steps_per_update / k)
//   grad_penalty     weight of a finite-difference input-gradient penalty; gp_eps its step, in
//                    normalised input units
//   auc_expert       expert transitions (evenly spaced) for the per-rollout AUC; 0 = off
//   warmup           the first k rollouts train the discriminator but mix no R_d in (R = R_f):
//                    from random weights it ranks a warm-started policy's transitions above the
//                    demonstrator's (AUC < 0.5) and would hand that policy an arbitrary reward
// A field added here is one line; its default must keep the behaviour from before it (older
// states load without it).
#define TP_AIRL_FIELDS(X)                                                      \
  X(int, obs_dim, nullptr, 0, 0, 0)                                            \
  X(int, act_dim, nullptr, 0, 0, 0)                                            \
  X(int, n_envs, nullptr, 1, 0, 0)                                             \
  X(std::vector<int>, hidden, "hidden", (std::vector<int>{128, 128}), 1, 4096) \
  X(double, lr, "lr", 3e-4, 0.0, 1.0)                                          \
  X(double, adam_eps, "adam_eps", 1e-8, 0.0, 1.0)                              \
  X(double, gamma, "gamma", 0.99, 0.0, 1.0)                                    \
  X(int, batch, "batch", 1024, 1, 1 << 22)                                     \
  X(int, steps_per_update, "steps_per_update", 4, 0, 1000)                     \
  X(DenseForm, dense_form, "dense_form", DenseForm::softplus, 0, 0)            \
  X(double, dense_scale, "dense_scale", 1.0, 0.0, 1e6)                         \
  X(RewardMix, mixer, "mixer", RewardMix::constant, 0, 0)                      \
  X(bool, normalize_obs, "normalize_obs", true, 0, 0)                          \
  X(double, obs_clip, "obs_clip", 10.0, 0.1, 1e6)                              \
  X(uint64_t, seed, "seed", 0, 0, int64_t(1) << 53)                            \
  X(double, label_smoothing, "label_smoothing", 0.0, 0.0, 0.49)                \
  X(double, input_noise, "input_noise", 0.0, 0.0, 100.0)                       \
  X(double, skip_above, "skip_above", 0.0, 0.0, 1.0)                           \
  X(int, update_every, "update_every", 1, 1, 1000000)                          \
  X(double, grad_penalty, "grad_penalty", 0.0, 0.0, 1e6)                       \
  X(double, gp_eps, "gp_eps", 0.1, 1e-4, 10.0)                                 \
  X(DenseNorm, dense_norm, "dense_norm", DenseNorm::none, 0, 0)                \
  X(int, auc_expert, "auc_expert", 2048, 0, 1 << 24)                           \
  X(int, warmup, "warmup", 0, 0, 1 << 30)                                      \
  X(Precision, precision, "precision", Precision::fp32, 0, 0)

struct AirlDef {
  TP_AIRL_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(AirlDef, TP_AIRL_FIELDS)

// Reads the AIRL options (the keys of TP_AIRL_FIELDS) with their defaults and ranges.
AirlDef read_airl_def(const Config& c, int obs_dim, int act_dim, int n_envs);

// Means over the discriminator steps of the last process() call (accuracies and loss are read
// from each step's forward pass, before its parameter update) and the mean R_d of its rollout.
// AIRL's statistics of one process() call, listed once: X(type, member, name, initial value,
// flags). The name is the statistic's key in the reward hook's report (the run's metrics) and in
// airl:stats(). Flags: kAirlReport = in the report; kAirlRankMean = averaged over the ranks of a
// data-parallel run (the rest are this rank's, or alike on every rank); kAirlIfSet = given only
// when >= 0 (-1: not measured); kAirlIfPenalty = in the report only with a gradient penalty.
//   disc_*           the discriminator's loss, accuracies and mean logits over the steps taken
//                    (mean logits spot a discriminator that wins); disc_steps counts the steps
//                    (0 once beta = 1), disc_skipped those whose update was skipped, disc_updates
//                    all steps so far; disc_gp the mean gradient-penalty term
//   dense_reward_mean  mean R_d (after dense_scale) over the rollout; dense_raw_mean the form's
//                    value before normalisation and dense_scale; mixed_reward_mean the reward
//                    handed to the learner; dense_weight 1 - beta of the call
//   dense_auc, f_auc ranking quality of R_d (the form in effect; normalisation keeps a ranking)
//                    and of f alone, for `auc_expert` demonstrator transitions (log pi of the
//                    current policy) against this rollout's
//   disc_gflop       GFLOP of the discriminator's products in the call (updates, R_d of the
//                    rollout, the AUC's expert scores; both lanes): what `bench train` sets
//                    against the BLAS's rate
//   disc_logp_rows   expert rows whose log pi(a|s) the call asked of the policy (one actor
//                    forward pass per row: the policy's share of AIRL's work)
enum : unsigned { kAirlReport = 1, kAirlRankMean = 2, kAirlIfSet = 4, kAirlIfPenalty = 8 };
#define TP_AIRL_STATS(X)                                                              \
  X(double, disc_loss, "disc_loss", 0.0, kAirlReport | kAirlRankMean)                 \
  X(double, disc_acc_expert, "disc_acc_expert", 0.0, kAirlReport | kAirlRankMean)     \
  X(double, disc_acc_policy, "disc_acc_policy", 0.0, kAirlReport | kAirlRankMean)     \
  X(double, logit_expert, "logit_expert", 0.0, kAirlReport | kAirlRankMean)           \
  X(double, logit_policy, "logit_policy", 0.0, kAirlReport | kAirlRankMean)           \
  X(double, dense_reward_mean, "dense_reward_mean", 0.0, kAirlReport | kAirlRankMean) \
  X(double, dense_raw_mean, "dense_raw_mean", 0.0, kAirlReport | kAirlRankMean)       \
  X(double, mixed_reward_mean, "mixed_reward_mean", 0.0, kAirlRankMean)               \
  X(double, dense_weight, "dense_weight", 0.0, 0)                                     \
  X(int, disc_steps, "disc_steps", 0, kAirlReport)                                    \
  X(int, disc_skipped, "disc_skipped", 0, kAirlReport)                                \
  X(int64_t, updates, "disc_updates", 0, 0)                                           \
  X(double, dense_auc, "dense_auc", -1.0, kAirlReport | kAirlRankMean | kAirlIfSet)   \
  X(double, f_auc, "f_auc", -1.0, kAirlReport | kAirlRankMean | kAirlIfSet)           \
  X(double, disc_gp, "disc_gp", 0.0, kAirlReport | kAirlRankMean | kAirlIfPenalty)    \
  X(double, disc_gflop, "disc_gflop", 0.0, kAirlReport)                               \
  X(int64_t, logp_rows, "disc_logp_rows", 0, kAirlReport)

struct AirlStats {
#define TP_AIRL_STATS_DECLARE(type, member, name, init, flags) type member = init;
  TP_AIRL_STATS(TP_AIRL_STATS_DECLARE)
#undef TP_AIRL_STATS_DECLARE
};

// f(name, value, flags) for every statistic of TP_AIRL_STATS, in list order, on a const or a
// mutable AirlStats.
template <class S, class F>
requires std::is_same_v<std::remove_const_t<S>, AirlStats>
void for_each_field(S& s, F&& f) {
#define TP_AIRL_STATS_VISIT(type, member, name, init, flags) f(name, s.member, unsigned(flags));
  TP_AIRL_STATS(TP_AIRL_STATS_VISIT)
#undef TP_AIRL_STATS_VISIT
}

// Accuracy of the current discriminator on a set of labelled transitions (no update).
struct AirlAccuracy {
  double expert = 0, policy = 0, loss = 0;
  bool skipped = false;  // train_step: the update was skipped (skip_above)
};

// The reward-phasing hook: trains the discriminator on each fresh rollout against the
// demonstrations, then writes R = R_f + (1 - beta) R_d (or the random variant) into
// rollout.rewards. Every batch is cut into two fixed lanes (a copy of the networks each; the
// lanes' gradients are summed in lane order), run on two threads when `threads` >= 2 and one
// after the other otherwise, so results never depend on the thread count.
class Airl : public RewardHook {
 public:
  Airl(const AirlDef& def, std::shared_ptr<const ExpertBuffer> expert, int threads = 1);

  const AirlDef& def() const { return def_; }
  const ExpertBuffer& expert() const { return *expert_; }
  std::shared_ptr<const ExpertBuffer> expert_ptr() const { return expert_; }
  const AirlStats& stats() const { return stats_; }
  AirlDiscriminator<float>& discriminator() { return disc_; }
  const AirlDiscriminator<float>& discriminator() const { return disc_; }
  const ObsNormalizer& obs_normalizer() const { return norm_; }
  const std::vector<float>& last_dense() const { return dense_; }

  void process(Rollout& rollout, BatchPolicy& policy, double beta) override;
  // disc_loss, disc_acc_expert, disc_acc_policy and dense_reward_mean of the last process().
  void report(std::vector<std::pair<std::string, double>>& out) const override;

  // One discriminator step: a batch of min(batch, T*N) policy transitions from `rollout` (all of
  // them when the rollout is no larger than the batch) against as many expert transitions drawn
  // without replacement. Returns that step's pre-update statistics.
  AirlAccuracy train_step(const Rollout& rollout, BatchPolicy& policy);

  // R_d of n transitions given raw observations (rows), actions, next observations, termination
  // flags and log pi(a|s). `f_out` (optional) receives f.
  void reward(const float* obs, const float* next_obs, const uint8_t* done, const float* logp,
              int n, float* r_d, float* f_out = nullptr);
  // Accuracy and loss over all of `rollout` (policy side, stored log-probs) and up to
  // `max_expert` evenly spaced transitions of `expert` (log pi of `policy`): held-out data can be
  // judged without training on it.
  AirlAccuracy accuracy(const Rollout& rollout, const ExpertBuffer& expert, BatchPolicy& policy,
                        int64_t max_expert);

  // The options a schedule changes between calls (airl:set, anneal.disc_lr), by config key: set
  // from `c` when present, read and range-checked by their field declarations.
  static constexpr std::array<const char*, 1> kLiveOptions = {"lr"};
  void set(const Config& c) {
    for (const char* key : kLiveOptions)
      if (c.has(key)) set_field_by_key(def_, c, key);
  }

  // Data-parallel training over K > 1 ranks (not owned; must outlive this), each with the same
  // options and demonstrations and its own rollout, and `batch` (a multiple of K) the whole
  // step's, batch / K transitions per side on each rank: every step's gradient is averaged over the
  // ranks (so the parameters stay the same bits everywhere), the skip decision and the reported
  // statistics are the ranks' means, the first rollout's input statistics and the running R_d
  // statistics merge every rank's rows in rank order, and each rank draws its samples, noise and
  // mixing from its own streams (rank_seed; rank 0 keeps the single-process ones). Called on a
  // fresh discriminator it seeds those streams; on a loaded one they are the rank's saved ones.
  void set_communicator(Communicator* comm);
  Communicator& communicator() const { return *comm_; }

  // The AUC of R_d and of f for demonstrator transitions against the given transitions (e.g. a
  // random policy's): the same statistic process() logs against the agent's rollout.
  struct RankingAuc {
    double dense = 0, f = 0;
  };
  RankingAuc auc_against(const Rollout& rollout, BatchPolicy& policy, int64_t max_expert);

  // Options, parameters, Adam moments and step count, normaliser, sampling RNG, mixer streams and
  // counters, with the demonstrations' size and checksum (the buffer itself is re-collected
  // deterministically and must match).
  std::vector<uint8_t> save() const;
  static std::unique_ptr<Airl> load(const std::vector<uint8_t>& bytes,
                                    std::shared_ptr<const ExpertBuffer> expert, int threads = 1);
  // The options alone, so a loader can rebuild the demonstrations before calling load().
  static AirlDef peek_def(const std::vector<uint8_t>& bytes, int64_t* expert_size = nullptr);

 private:
  void gather_policy(const Rollout& ro, const int64_t* idx, int M);
  void gather_expert(const ExpertBuffer& e, const int64_t* idx, int M, BatchPolicy& policy);
  // Normalises rows [0, M) of s_ and s2_ and runs both lanes' forward passes (lane 0 on the first
  // half, lane 1 on the rest); logit_ and f_ then hold M values. `noise` > 0 adds Gaussian noise
  // of that std to the normalised inputs (discriminator training only).
  void evaluate_gathered(int M, double noise = 0.0);
  // Runs both lanes' forward passes on already normalised rows [0, M) of s_ and s2_.
  void forward_lanes(int M);
  // train_step's gradient with the input-gradient penalty (grad_penalty > 0); returns the loss.
  double gp_step(int M);
  // Backward through both lanes with per-sample d loss / d logit in `dl` (rows [0, M)); the
  // lanes' gradients are added into `acc` (lane order).
  void backward_lanes(int M, const std::vector<double>& dl, std::vector<float>& acc);
  // R_d (raw form, before normalisation and scale) and f of `n` demonstrator transitions evenly
  // spaced over the buffer, with log pi of `policy`.
  void expert_scores(BatchPolicy& policy, int64_t max_expert, std::vector<double>& r,
                     std::vector<double>& f);
  // R_d (raw form) and f of every transition of `ro`, with its stored log-probs.
  void rollout_scores(const Rollout& ro, std::vector<double>& r, std::vector<double>& f);
  template <class F>
  void run_lanes(const F& fn);  // fn(lane) for lanes 0 and 1

  // Averages the gradient in disc_.grads() over the ranks (nothing on one rank).
  void average_gradient();
  // The ranks' means of a process() call's statistics (nothing on one rank).
  void average_stats();
  // The streams of rank `rank` (sampling, mixing, noise): rank 0's are the single-process ones.
  void seed_streams(int rank);

  AirlDef def_;
  Communicator* comm_ = &single_process();
  std::shared_ptr<const ExpertBuffer> expert_;
  AirlDiscriminator<float> disc_;   // lane 0; owns the parameters Adam updates
  AirlDiscriminator<float> lane1_;  // lane 1: a copy of the networks, synced before each use
  std::unique_ptr<ThreadPool> pool_;
  int split_ = 0;  // rows of the last evaluate_gathered() handled by lane 0
  std::vector<float> f_, logit_;
  Adam<float> adam_;
  ObsNormalizer norm_;
  Rng rng_;
  RewardMixer mixer_;
  AirlStats stats_;
  int64_t updates_ = 0;
  int64_t logp_rows_ = 0;        // expert rows sent to the policy's log_prob, in all (a work count)
  int64_t rollouts_ = 0;         // process() calls that trained (or would have, for update_every)
  Rng noise_rng_;                // input noise and the penalty's directions (own stream: the
                                 // sampling stream stays as it was without them)
  RunningMeanStd dense_rms_{1};  // statistics of raw R_d for dense_norm = running
  bool norm_fitted_ = false;     // the first rollout's states are merged into the statistics
  // Batch buffers: rows [0, M) are policy transitions, [M, 2M) expert ones.
  void size_rows(int M);
  std::vector<float> s_, s2_, logp_, act_, dense_;
  std::vector<double> raw_, fr_, auc_r_, auc_f_;  // per-rollout scores (R_d of the form, f)
  std::vector<float> s_base_, s2_base_, gp_grads_;
  std::vector<uint8_t> done_, label_;
  std::vector<int64_t> idx_, perm_;
};

}  // namespace tp
