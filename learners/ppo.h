// PPO on the batched core's rollouts, with the importance-sampled term for demonstrator steps.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "batch/rollout.h"
#include "batch/thread_pool.h"
#include "core/config.h"
#include "core/rng.h"
#include "learners/actor_critic.h"
#include "learners/adam.h"
#include "learners/normalizer.h"
#include "learners/ppo_loss.h"

namespace tp {

struct PpoDef {
  ActorCriticDef net;
  double gamma = 0.99, lam = 0.95;
  double lr = 3e-4, adam_eps = 1e-5;
  double clip = 0.2, ent_coef = 0.0, vf_coef = 0.5, max_grad_norm = 0.5;
  int epochs = 3, minibatch = 2048;
  ValueLoss value_loss = ValueLoss::half_mse;
  double vf_clip = 0.0;  // clip range of clipped_only (SB3 clip_range_vf); clipped uses `clip`
  bool normalize_reward = true;
  double reward_clip = 10.0;
  bool normalize_adv = true;
  DemoTerm demo_term = DemoTerm::sn_clip;
  IsNorm is_norm = IsNorm::demo_only;
  double logz_weight = 1e-3, rho_bar = 1.0;
  double target_kl = 0.0;  // > 0: stop the epochs early once an epoch's mean approx_kl exceeds it
  DemoLikelihood demo_likelihood = DemoLikelihood::gaussian;
  DemoInjected demo_injected = DemoInjected::in;
  // false: the observation statistics stay as they are (e.g. as behaviour cloning fitted them),
  // so the inputs of a warm-started network do not drift with the agent's own state visits.
  bool update_obs_norm = true;
  // The first `critic_warmup` updates train the critic alone (the value head on the shared
  // trunk's features, or the whole critic network), so a warm-started actor is not moved by
  // advantages from an untrained critic, nor its trunk by the first large value-loss gradients.
  int critic_warmup = 0;
  DemoLogp demo_logp = DemoLogp::behaviour;
  // Guide term (an auxiliary imitation loss, not in the paper): guide_coef * decay^k times the
  // behaviour-cloning loss `guide_loss` towards the demonstrator's action, averaged over the
  // minibatch, at update k. guide_on = demo: on the steps the demonstrator's script controlled
  // (DAPG's decaying demonstration term on the phased task's own demonstrator steps);
  // all: on every step, labelled by asking the demonstrator what it would do there (DAgger's
  // labels; needs Rollout::expert_actions). 0 = off.
  double guide_coef = 0.0, guide_decay = 1.0;
  GuideOn guide_on = GuideOn::demo;
  BcLoss guide_loss = BcLoss::nll_clipped;
  uint64_t seed = 0;
};

// Reads every PPO option from `c` with its default and range (keys in docs/learners.md). The
// caller calls c.reject_unknown() once all layers have read their keys.
PpoDef read_ppo_def(const Config& c, int obs_dim, int act_dim);

// Statistics of one update (means over its minibatch steps unless noted), as one field list:
// X(type, name, initial value). Lua tables and logs are made from it field by field.
#define TP_PPO_STATS(X)                                                                  \
  X(double, policy_loss, 0.0)                                                            \
  X(double, value_loss, 0.0)                                                             \
  X(double, entropy, 0.0)                                                                \
  X(double, total_loss, 0.0)                                                             \
  X(double, approx_kl, 0.0)                                                              \
  X(double, clip_frac, 0.0)                                                              \
  X(double, explained_variance, 0.0)                                                     \
  X(double, grad_norm, 0.0) /* pre-clip global norm */                                   \
  X(double, lr, 0.0)                                                                     \
  X(double, ent_coef, 0.0)                                                               \
  X(double, demo_share, 0.0)                                                             \
  X(double, demo_rho_mean, 0.0)                                                          \
  X(double, demo_rho_max, 0.0)                                                           \
  X(double, demo_clipped, 0.0)                                                           \
  X(double, demo_ess, 0.0)                                                               \
  X(double, demo_logp, 0.0)                                                              \
  X(double, demo_z, 0.0)                                                                 \
  X(double, demo_loss_share, 0.0)                                                        \
  X(double, guide_coef, 0.0) /* weight of the guide term in this update */               \
  X(double, guide_loss, 0.0) /* its BC loss over the labelled steps (before the weight) */ \
  X(double, guide_share, 0.0) /* labelled steps / minibatch */                           \
  X(double, reward_scale, 1.0) /* 1 / sqrt(var + 1e-8) of the reward normaliser after */ \
  X(int64_t, ratio_limited, 0)                                                           \
  X(int, minibatch_steps, 0)                                                             \
  X(int, epochs, 0)

struct PpoStats {
#define TP_PPO_STATS_DECLARE(type, name, init) type name = init;
  TP_PPO_STATS(TP_PPO_STATS_DECLARE)
#undef TP_PPO_STATS_DECLARE
  double seconds = 0, samples_per_s = 0;  // update only: epochs * batch / seconds
  double prepare_seconds = 0;  // normalising the batch and GAE, before the epochs
  std::vector<double> log_std;
};

// f(name, value) for every field of TP_PPO_STATS (not the timings or log_std).
template <class F>
void for_each_field(const PpoStats& s, F&& f) {
#define TP_PPO_STATS_VISIT(type, name, init) f(#name, s.name);
  TP_PPO_STATS(TP_PPO_STATS_VISIT)
#undef TP_PPO_STATS_VISIT
}

// One training batch, already normalised: obs is obs_dim x B column-major (the rollout's
// row-major [T x N x obs_dim] array is exactly that layout).
struct PpoBatch {
  int B = 0;
  const float* obs = nullptr;     // obs_dim x B, normalised
  const float* act = nullptr;     // act_dim x B
  const float* logp = nullptr;    // B behaviour log-probs
  const float* values = nullptr;  // B V_old
  const float* adv = nullptr;     // B raw advantages
  const float* ret = nullptr;     // B value targets
  const uint8_t* demo = nullptr;  // B flags or null
  const float* expert = nullptr;  // act_dim x B demonstrator labels (guide_on = all) or null
};

class Ppo {
 public:
  // n_envs: instances per rollout (the reward normaliser keeps one return per instance).
  Ppo(const PpoDef& def, int n_envs, ThreadPool* pool);

  const PpoDef& def() const { return def_; }
  ActorCritic& policy() { return policy_; }
  const ActorCritic& policy() const { return policy_; }
  int n_envs() const { return n_envs_; }
  int64_t iteration() const { return iteration_; }

  // Normalises rewards, computes GAE, trains, then merges the rollout's observations into the
  // observation statistics (so collection and training saw identically normalised inputs).
  PpoStats update(const Rollout& ro);
  // The epochs of shuffled minibatches on a prepared batch.
  PpoStats train(const PpoBatch& batch);

  // Schedules: take effect from the next minibatch step.
  void set_lr(double lr);
  void set_ent_coef(double c);
  void set_clip(double c);

  // Everything needed to continue bit-identically: options, parameters, Adam moments and step,
  // normalisers, the minibatch RNG, the iteration counter, and caller-owned extras (e.g. the
  // rollout collector's and control mixer's states).
  std::vector<uint8_t> save(const std::map<std::string, std::vector<uint8_t>>& extras = {}) const;
  static std::unique_ptr<Ppo> load(const std::vector<uint8_t>& bytes, ThreadPool* pool,
                                   std::map<std::string, std::vector<uint8_t>>* extras = nullptr);
  void save_file(const std::string& path,
                 const std::map<std::string, std::vector<uint8_t>>& extras = {}) const;
  static std::vector<uint8_t> read_file(const std::string& path);

  const Adam<float>& optimizer() const { return adam_; }

 private:
  void minibatch_step(const PpoBatch& b, const int* idx, int M, PpoStats& acc, double& kl_epoch);
  void old_policy_logp(const Rollout& ro);
  double global_norm();
  void adam_step(double factor);
  double guide_weight() const;
  // Adds the guide term's gradient over the gm labelled rows (g_rows_, g_act_) to dmean (A x M)
  // and dlog_std, and its unweighted loss to acc.
  void add_guide(const float* mean, int M, float* dmean, float* dlog_std, PpoStats& acc, int gm);

  PpoDef def_;
  int n_envs_;
  ThreadPool* pool_;
  ActorCritic policy_;
  Adam<float> adam_;
  RewardNormalizer reward_norm_;
  Rng rng_;
  int64_t iteration_ = 0;
  PolicyLossWork work_;
  // Preallocated per-update and per-minibatch buffers.
  std::vector<float> obs_, rew_, adv_, ret_, logp_;
  std::vector<float> mb_obs_, mb_act_, mb_logp_, mb_val_, mb_adv_, mb_ret_, dmean_, dvalue_;
  std::vector<float> g_mean_, g_act_, g_dmean_;  // the guide term's labelled rows
  std::vector<int> g_rows_;
  std::vector<uint8_t> mb_demo_;
  std::vector<int> perm_;
  std::vector<double> partial_;
  std::vector<std::pair<size_t, size_t>> critic_ranges_;  // [begin, end) trained in warm-up
};

// Writes/reads a PpoDef field by field (checkpoint format).
void write_ppo_def(ByteWriter& w, const PpoDef& d);
// `version` is the checkpoint's format version (older ones lack the later fields: defaults).
PpoDef read_ppo_def(ByteReader& r, uint32_t version);

}  // namespace tp
