// DDPG (Lillicrap et al. 2016) and its TD3 form (Fujimoto et al. 2018): a deterministic actor,
// one or two critics and their Polyak-averaged targets, with the behaviour-cloning loss and
// Q-filter of Nair et al. 2018 for demonstration rows.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/config.h"
#include "core/fields.h"
#include "core/rng.h"
#include "learners/adam.h"
#include "learners/mlp.h"
#include "learners/normalizer.h"

namespace tp {

// The update's options, listed once (core/fields.h): X(type, member, config key, default, lo,
// hi). The defaults are DDPG as CleanRL/SB3 run it; TD3 sets twin, policy_delay and target_noise
// (taskphase.td3 does). Read by hand beside the list: sizes (from the env) and the seed.
// Actions are in the learner's own space [-1, 1]^act_dim (the env's box mapped affinely), where
// every noise scale below is measured, as in SB3 and the HER reference.
//   twin / policy_delay / target_noise(_clip)  TD3's clipped double Q, delayed actor and target
//                     updates, and target policy smoothing (0.2, clipped at 0.5)
//   polyak            target <- polyak * target + (1 - polyak) * online (SB3 tau = 0.005)
//   action_l2         the HER reference's penalty on the squared mean action (1.0 there)
//   target_low/high   TD targets clipped to [target_low, target_high]: the returns a reward range
//                     allows. The HER reference clips to [-1/(1 - gamma), 0] for its rewards
//                     {-1, 0}; with the arm's {0, 1} (the paper's scaling) that is
//                     [0, 1/(1 - gamma)], and a clip of the wrong sign pins every Q at 0
//   q_coef / bc_coef  actor loss = q_coef * (-mean Q + action_l2 * mean a^2) + bc_coef * the sum
//                     over demonstration rows of |pi(s) - a_demo|^2 (Nair et al.'s lambda_1 and
//                     lambda_2: 0.001 and 0.0078 in the reference), each row kept only where
//                     Q(s, a_demo) > Q(s, pi(s)) with q_filter
//   norm_obs          normalise observations by running statistics clipped at +-obs_clip (the
//                     HER reference: 5), updated from every stored episode
#define TP_DDPG_FIELDS(X)                                                      \
  X(int, obs_dim, nullptr, 0, 0, 0)                                            \
  X(int, act_dim, nullptr, 0, 0, 0)                                            \
  X(std::vector<int>, hidden, "hidden", (std::vector<int>{256, 256}), 1, 4096) \
  X(Activation, activation, "activation", Activation::relu, 0, 0)              \
  X(bool, twin, "twin", false, 0, 0)                                           \
  X(int, policy_delay, "policy_delay", 1, 1, 1000)                             \
  X(double, target_noise, "target_noise", 0.0, 0.0, 10.0)                      \
  X(double, target_noise_clip, "target_noise_clip", 0.5, 0.0, 10.0)            \
  X(double, gamma, "gamma", 0.99, 0.0, 1.0)                                    \
  X(double, polyak, "polyak", 0.995, 0.0, 1.0)                                 \
  X(double, actor_lr, "actor_lr", 1e-3, 0.0, 1.0)                              \
  X(double, critic_lr, "critic_lr", 1e-3, 0.0, 1.0)                            \
  X(double, adam_eps, "adam_eps", 1e-8, 1e-12, 1.0)                            \
  X(double, action_l2, "action_l2", 0.0, 0.0, 1e3)                             \
  X(double, target_low, "target_low", -1e30, -1e30, 1e30)                      \
  X(double, target_high, "target_high", 1e30, -1e30, 1e30)                     \
  X(double, q_coef, "q_coef", 1.0, 0.0, 1e6)                                   \
  X(double, bc_coef, "bc_coef", 0.0, 0.0, 1e6)                                 \
  X(bool, q_filter, "q_filter", true, 0, 0)                                    \
  X(bool, normalize_obs, "norm_obs", false, 0, 0)                              \
  X(double, obs_clip, "obs_clip", 5.0, 1e-3, 1e6)                              \
  X(uint64_t, seed, nullptr, 1, 0, 0)                                          \
  X(Precision, precision, "precision", Precision::fp32, 0, 0)

struct DdpgDef {
  TP_DDPG_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(DdpgDef, TP_DDPG_FIELDS)

// Reads the options of `c` into `d` (which holds the defaults, e.g. TD3's).
void read_ddpg_def(const Config& c, DdpgDef& d);

// One update's statistics: X(type, name, initial value).
#define TP_DDPG_STATS(X)                                                                         \
  X(double, critic_loss, 0.0)    /* mean squared TD error (summed over twin critics) */          \
  X(double, actor_loss, 0.0)     /* the full actor loss, when the actor was updated */           \
  X(double, q_mean, 0.0)         /* mean Q(s, a) of the batch's stored actions (first critic) */ \
  X(double, q_pi_mean, 0.0)      /* mean Q(s, pi(s)) at the last actor update */                 \
  X(double, target_mean, 0.0)    /* mean TD target */                                            \
  X(double, bc_loss, 0.0)        /* the cloning sum before bc_coef (demonstration rows) */       \
  X(double, q_filter_share, 0.0) /* demonstration rows the Q-filter kept */                      \
  X(double, critic_grad_norm, 0.0)                                                               \
  X(double, actor_grad_norm, 0.0)                                                                \
  X(int64_t, actor_updates, 0)

struct DdpgStats {
#define TP_DDPG_STATS_DECLARE(type, name, init) type name = init;
  TP_DDPG_STATS(TP_DDPG_STATS_DECLARE)
#undef TP_DDPG_STATS_DECLARE
};

template <class F>
void for_each_field(const DdpgStats& s, F&& f) {
#define TP_DDPG_STATS_VISIT(type, name, init) f(#name, s.name);
  TP_DDPG_STATS(TP_DDPG_STATS_VISIT)
#undef TP_DDPG_STATS_VISIT
}

// A training batch, rows are transitions (row-major [B x dim], i.e. column-major dim x B).
// Observations are raw (the learner normalises them); actions in [-1, 1]. The last `demo` rows
// are demonstration transitions (the cloning loss and the Q-filter apply to them).
struct DdpgBatch {
  int B = 0, demo = 0;
  std::vector<float> obs, act, reward, next_obs;
  std::vector<uint8_t> terminal;
};

class Ddpg {
 public:
  explicit Ddpg(const DdpgDef& def);

  const DdpgDef& def() const { return def_; }
  int64_t updates() const { return updates_; }
  int64_t actor_updates() const { return actor_updates_; }
  ObsNormalizer& obs_normalizer() { return obs_norm_; }
  const ObsNormalizer& obs_normalizer() const { return obs_norm_; }

  // Mean actions pi(obs) in [-1, 1] for n raw observations ([n x obs_dim] -> [n x act_dim]).
  void act(const float* obs, int n, float* action);
  // Q1(obs, action) for n rows.
  void q_value(const float* obs, const float* action, int n, float* q);

  // One gradient step of the critic(s); the actor's (and the targets' Polyak step, unless
  // `sync_targets` is false) every policy_delay-th call. Returns this step's statistics.
  DdpgStats update(const DdpgBatch& batch, bool sync_targets = true);
  // One Polyak step of every target towards its online network.
  void update_targets();

  // The losses update() descends and their gradients with respect to critic k's or the actor's
  // parameters at the current parameters, without a step (gradient checks; target_noise must be
  // 0 for a repeatable critic loss, since the smoothing noise is drawn anew).
  double critic_loss_grad(const DdpgBatch& batch, int k, std::vector<float>* grad);
  double actor_loss_grad(const DdpgBatch& batch, std::vector<float>* grad);

  // Parameters in one vector each: actor, then critic 1 and 2 (twin only), and their targets.
  const std::vector<float>& actor_params() const { return actor_; }
  const std::vector<float>& critic_params(int k) const { return critic_[k]; }
  std::vector<float>& actor_params() { return actor_; }
  std::vector<float>& critic_params(int k) { return critic_[k]; }
  const std::vector<float>& actor_target() const { return actor_t_; }
  const std::vector<float>& critic_target(int k) const { return critic_t_[k]; }
  const MlpShape& actor_shape() const { return actor_net_.shape(); }
  const MlpShape& critic_shape() const { return critic_net_.shape(); }

  // Everything to continue bit-identically (options, parameters, targets, Adam, normaliser).
  void save(ByteWriter& w) const;
  static std::unique_ptr<Ddpg> load(ByteReader& r);

 private:
  int critics() const { return def_.twin ? 2 : 1; }
  void actor_forward(const std::vector<float>& params, const float* obs_n, int n, float* out);
  void normalize(const std::vector<float>& raw, int n, std::vector<float>& out) const;
  void check_batch(const DdpgBatch& b) const;
  // Normalised observations (obs_n_, next_n_) and the TD targets (y_) of a batch.
  void prepare(const DdpgBatch& b);
  // Critic k's loss on prepared rows (q_ keeps its Q of the stored actions), its gradient into
  // grad when given.
  double critic_pass(const DdpgBatch& b, int k, float* grad);
  // The actor's loss on prepared rows, its gradient into grad when given.
  double actor_pass(const DdpgBatch& b, float* grad, DdpgStats& st);

  DdpgDef def_;
  Mlp<float> actor_net_, critic_net_;
  std::vector<float> actor_, actor_t_, critic_[2], critic_t_[2];
  std::vector<float> actor_grad_, critic_grad_;
  Adam<float> actor_adam_, critic_adam_[2];
  ObsNormalizer obs_norm_;
  Rng noise_rng_;  // target policy smoothing
  int64_t updates_ = 0, actor_updates_ = 0;
  // Scratch, sized by the first update.
  std::vector<float> obs_n_, next_n_, x_, a_next_, q_, q_next_, y_, dq_, dx_, a_pi_, da_;
};

}  // namespace tp
