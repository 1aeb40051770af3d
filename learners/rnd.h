// Random network distillation (Burda et al. 2018): the predictor's error on a fixed random
// network's features as an intrinsic reward for PPO, with its normalisers and checkpoint.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "batch/rollout.h"
#include "core/config.h"
#include "core/fields.h"
#include "core/rng.h"
#include "learners/adam.h"
#include "learners/mlp.h"
#include "learners/normalizer.h"

namespace tp {

// RND's options, listed once (core/fields.h): X(type, member, config key, default, lo, hi). They
// are the keys of taskphase.ppo(env, {rnd = {...}}). Read by hand beside the list: the sizes
// (from the env) and the seed (derived from PPO's); `hidden` holds whole layer widths.
//   hidden, features  target and predictor: the same MLP, obs -> hidden -> features (the
//                     paper's appendix: two tanh layers of 32, 16 output features)
//   int_coef/ext_coef A = ext_coef * A_ext + int_coef * A_int (the reference's 2 and 1)
//   int_gamma         discount of the intrinsic returns (0.99, the reference's `gamma`); the
//                     extrinsic one is PPO's `gamma`; both use PPO's `lam`
//   proportion        share of each minibatch's rows the predictor trains on (0.25, the
//                     reference's proportion_of_exp_used_for_predictor_update for 32 envs: the
//                     predictor must not learn faster than the policy explores)
//   lr, adam_eps      the predictor's own Adam (the reference shares one Adam with the policy:
//                     per-parameter, so separate moments over disjoint parameters are the same)
//   obs_clip          RND's own observation normaliser clips at +-obs_clip (5, the reference)
//   init_steps        uniformly random actions per instance whose observations seed that
//                     normaliser before the first update (the reference: 50 rollouts of 128)
#define TP_RND_FIELDS(X)                                                    \
  X(int, obs_dim, nullptr, 0, 0, 0)                                         \
  X(int, n_envs, nullptr, 1, 0, 0)                                          \
  X(std::vector<int>, hidden, "hidden", (std::vector<int>{32, 32}), 1, 4096) \
  X(Activation, activation, "activation", Activation::tanh, 0, 0)           \
  X(int, features, "features", 16, 1, 4096)                                 \
  X(double, int_coef, "int_coef", 1.0, 0.0, 1e3)                            \
  X(double, ext_coef, "ext_coef", 2.0, 0.0, 1e3)                            \
  X(double, int_gamma, "int_gamma", 0.99, 0.0, 1.0)                         \
  X(double, proportion, "proportion", 0.25, 1e-3, 1.0)                      \
  X(double, lr, "lr", 3e-4, 0.0, 1.0)                                       \
  X(double, adam_eps, "adam_eps", 1e-5, 1e-12, 1.0)                         \
  X(double, obs_clip, "obs_clip", 5.0, 1e-3, 1e6)                           \
  X(int, init_steps, "init_steps", 6400, 0, 1 << 24)                        \
  X(uint64_t, seed, nullptr, 0, 0, 0)                                       \
  X(Precision, precision, "precision", Precision::fp32, 0, 0)

struct RndDef {
  // Off unless taskphase.ppo got `rnd`; not a field: a checkpoint has RND exactly when it holds
  // its state, so PPO checkpoints without RND keep their bytes.
  bool on = false;
  TP_RND_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(RndDef, TP_RND_FIELDS)

// Reads the rnd.KEY options of `c` into `d`, which holds the defaults; the caller rejects
// unknown keys.
void read_rnd_def(const Config& c, RndDef& d);

// Statistics of one update with RND, as one field list: X(type, name, initial value).
#define TP_RND_STATS(X)                                                                          \
  X(double, int_reward_mean, 0.0) /* normalised intrinsic reward over the rollout */             \
  X(double, int_reward_std, 0.0)                                                                 \
  X(double, int_reward_max, 0.0)                                                                 \
  X(double, int_error_mean, 0.0) /* the predictor's raw error before normalisation */            \
  X(double, int_return_std, 0.0) /* running std of the discounted intrinsic returns (divisor) */ \
  X(double, int_value_loss, 0.0) /* the intrinsic head's value loss, mean over minibatches */    \
  X(double, int_explained_variance, 0.0)                                                         \
  X(double, predictor_loss, 0.0)  /* mean over minibatches, on the rows trained on */            \
  X(double, predictor_share, 0.0) /* rows trained on / minibatch rows */                         \
  X(int64_t, rnd_init_steps, 0)   /* random steps that seeded the normaliser (first update) */

struct RndStats {
#define TP_RND_STATS_DECLARE(type, name, init) type name = init;
  TP_RND_STATS(TP_RND_STATS_DECLARE)
#undef TP_RND_STATS_DECLARE
};

template <class F>
void for_each_field(const RndStats& s, F&& f) {
#define TP_RND_STATS_VISIT(type, name, init) f(#name, s.name);
  TP_RND_STATS(TP_RND_STATS_VISIT)
#undef TP_RND_STATS_VISIT
}

// GAE over a [T x N] rollout that ignores episode ends: RND's intrinsic return is one stream per
// instance, so the value of the next stored observation bootstraps every step (after an episode
// end that is the new episode's first observation) and last_values bootstraps t = T - 1.
void intrinsic_gae(int T, int N, const float* rewards, const float* values,
                   const float* last_values, double gamma, double lam, float* advantages,
                   float* returns);

// Scales intrinsic rewards by the running std of a per-instance discounted intrinsic return
// (ret <- ret * gamma + r, never reset: non-episodic). The whole rollout's returns are merged
// into the statistics as one batch before any reward is divided (as the reference).
class IntrinsicRewardNormalizer {
 public:
  IntrinsicRewardNormalizer() = default;
  IntrinsicRewardNormalizer(int n, double gamma) : ret_(n, 0.0), gamma_(gamma) {}

  // rewards: [T x N] raw; out: [T x N] (may alias) r / sqrt(var + 1e-8).
  void apply(int T, int N, const float* rewards, float* out);
  double var() const { return rms_.var()[0]; }
  const std::vector<double>& returns() const { return ret_; }

  void save(ByteWriter& w) const;
  void load(ByteReader& r);

 private:
  RunningMeanStd rms_{1};
  std::vector<double> ret_, batch_;
  double gamma_ = 0.99;
};

template <class S>
using RndVector = std::vector<S, Eigen::aligned_allocator<S>>;

// The target (never trained) and the predictor, both MLPs over RND's own normalised
// observations, with the predictor's Adam and the two normalisers. PPO (learners/ppo.h) calls
// prepare() once per rollout and train_step() once per minibatch.
class Rnd {
 public:
  explicit Rnd(const RndDef& def);

  const RndDef& def() const { return def_; }
  const RndVector<float>& target_params() const { return target_params_; }
  const RndVector<float>& predictor_params() const { return predictor_params_; }
  const ObsNormalizer& obs_normalizer() const { return obs_norm_; }
  const IntrinsicRewardNormalizer& reward_normalizer() const { return int_norm_; }

  // Observation statistics seeded from random-action steps (once, before the first update).
  bool seeded() const { return seeded_; }
  void seed_observations(const float* rows, int n);
  void mark_seeded() { seeded_ = true; }

  // The predictor's error mean_f (pred_f - target_f)^2 of n raw observations (rows), with the
  // current statistics.
  void errors(const float* rows, int n, float* out);

  // For rollout `ro`: writes the normalised intrinsic reward of every step (the error on the
  // observation the step led to, Rollout::next_obs) into r_int [T x N], keeps those
  // observations, normalised, as the predictor's training rows, then merges the rollout's
  // observations into the statistics (the reference's order: rewards with the statistics the
  // rollout was collected under, training with the updated ones). Fills the reward statistics.
  void prepare(const Rollout& ro, float* r_int);
  // One predictor step on the prepared rows idx[0, M), of which each is kept with probability
  // `proportion`; returns the loss on the kept rows (0 and no step when none is kept) and adds
  // the kept share to *share.
  double train_step(const int* idx, int M, double* share);

  // Statistics of the last prepare() (the reward fields).
  const RndStats& stats() const { return stats_; }

  // Options, both networks, Adam moments and step, normalisers, the mask RNG and the seeded flag.
  std::vector<uint8_t> save() const;
  static std::unique_ptr<Rnd> load(const std::vector<uint8_t>& bytes);
  static RndDef peek_def(const std::vector<uint8_t>& bytes);

 private:
  MlpShape shape() const;
  // Target and predictor outputs for n normalised rows (column-major obs_dim x n).
  void features(const float* x, int n);

  RndDef def_;
  Mlp<float> target_, predictor_;
  RndVector<float> target_params_, predictor_params_, grads_;
  Adam<float> adam_;
  ObsNormalizer obs_norm_;
  IntrinsicRewardNormalizer int_norm_;
  Rng rng_;
  bool seeded_ = false;
  RndStats stats_;
  // Prepared rows of the last rollout: normalised next observations and their target features.
  RndVector<float> rows_, target_feat_, mb_x_, mb_t_, dout_;
  std::vector<float> raw_;
};

}  // namespace tp
