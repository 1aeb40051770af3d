// PPO on the batched core's rollouts, with the importance-sampled term for demonstrator steps.
#pragma once

#include <array>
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
#include "learners/rnd.h"
#include "parallel/communicator.h"

namespace tp {

// PPO's own options, listed once (core/fields.h): X(type, member, config key, default, lo, hi).
// With the network's (TP_ACTOR_CRITIC_FIELDS) and the loss head's (TP_POLICY_LOSS_FIELDS) they
// drive read_ppo_def, the checkpoint and agent:info(). Read by hand beside the list: `value_clip`,
// the older spelling of value_loss = clipped (it sets value_loss's default), and the network's
// seed, derived from `seed`.
//   value_loss/vf_clip  vf_clip is the clip range of clipped_only (SB3 clip_range_vf); clipped
//                       uses the loss head's `clip`
//   target_kl           > 0: stop the epochs early once an epoch's mean approx_kl exceeds it
//   update_obs_norm     false: the observation statistics stay as they are (e.g. as behaviour
//                       cloning fitted them), so the inputs of a warm-started network do not
//                       drift with the agent's own state visits
//   critic_warmup       the first `critic_warmup` updates train the critic alone (the value
//                       head on the shared trunk's features, or the whole critic network), so a
//                       warm-started actor is not moved by advantages from an untrained critic,
//                       nor its trunk by the first large value-loss gradients
//   guide_*             the guide term (an auxiliary imitation loss, not in the paper):
//                       guide_coef * decay^k times the behaviour-cloning loss `guide_loss`
//                       towards the demonstrator's action, averaged over the minibatch, at
//                       update k. guide_on = demo: on the steps the demonstrator's script
//                       controlled (DAPG's decaying demonstration term on the phased task's own
//                       demonstrator steps); all: on every step, labelled by asking the
//                       demonstrator what it would do there (DAgger's labels; needs
//                       Rollout::expert_actions). 0 = off. guide_filter = advantage leaves
//                       the agent's own steps with a positive advantage (raw, before
//                       normalisation) to PPO alone.
// A field added here is one line; its default must keep the behaviour from before it (older
// checkpoints load without it).
#define TP_PPO_FIELDS(X)                                                \
  X(double, gamma, "gamma", 0.99, 0.0, 1.0)                             \
  X(double, lam, "lam", 0.95, 0.0, 1.0)                                 \
  X(double, lr, "lr", 3e-4, 0.0, 1.0)                                   \
  X(double, adam_eps, "adam_eps", 1e-5, 1e-12, 1.0)                     \
  X(double, vf_coef, "vf_coef", 0.5, 0.0, 100.0)                        \
  X(double, max_grad_norm, "max_grad_norm", 0.5, 0.0, 1e9)              \
  X(int, epochs, "epochs", 3, 1, 1000)                                  \
  X(int, minibatch, "minibatch", 2048, 1, 1 << 24)                      \
  X(ValueLoss, value_loss, "value_loss", ValueLoss::half_mse, 0, 0)     \
  X(double, vf_clip, "vf_clip", 0.2, 1e-6, 1e9)                         \
  X(bool, normalize_reward, "norm_reward", true, 0, 0)                  \
  X(double, reward_clip, "reward_clip", 10.0, 1e-3, 1e9)                \
  X(double, target_kl, "target_kl", 0.0, 0.0, 1e3)                      \
  X(bool, update_obs_norm, "norm_obs_update", true, 0, 0)               \
  X(int, critic_warmup, "critic_warmup", 0, 0, 1 << 30)                 \
  X(DemoLogp, demo_logp, "demo_logp", DemoLogp::behaviour, 0, 0)        \
  X(double, guide_coef, "guide_coef", 0.0, 0.0, 1e6)                    \
  X(double, guide_decay, "guide_decay", 1.0, 0.0, 1.0)                  \
  X(GuideOn, guide_on, "guide_on", GuideOn::demo, 0, 0)                 \
  X(BcLoss, guide_loss, "guide_loss", BcLoss::nll_clipped, 0, 0)        \
  X(GuideFilter, guide_filter, "guide_filter", GuideFilter::none, 0, 0) \
  X(uint64_t, seed, "seed", 1, 0, INT64_MAX)

struct PpoDef {
  ActorCriticDef net;
  PolicyLossDef loss;  // clip, ent_coef, norm_adv and the demonstrator term
  TP_PPO_FIELDS(TP_FIELD_DECLARE)
  // Intrinsic rewards (taskphase.ppo's `rnd` table; off by default). Its record travels in the
  // checkpoint's "rnd" extra, so a checkpoint without RND is the same bytes as before RND existed.
  RndDef rnd;
};
TP_FIELD_VISITORS(PpoDef, TP_PPO_FIELDS)

// Reads every PPO option from `c` with its default and range (keys in docs/learners.md), and the
// RND section: `rnd = true` (the defaults) or `rnd.KEY` keys (a Lua table rnd = {...}). The
// caller calls c.reject_unknown() once all layers have read their keys.
PpoDef read_ppo_def(const Config& c, int obs_dim, int act_dim);

// Statistics of one update (means over its minibatch steps unless noted), as one field list:
// X(type, name, initial value). Lua tables and logs are made from it field by field.
#define TP_PPO_STATS(X)                                                                      \
  X(double, policy_loss, 0.0)                                                                \
  X(double, value_loss, 0.0)                                                                 \
  X(double, entropy, 0.0)                                                                    \
  X(double, total_loss, 0.0)                                                                 \
  X(double, approx_kl, 0.0)                                                                  \
  X(double, clip_frac, 0.0)                                                                  \
  X(double, explained_variance, 0.0)                                                         \
  X(double, grad_norm, 0.0) /* pre-clip global norm */                                       \
  X(double, lr, 0.0)                                                                         \
  X(double, ent_coef, 0.0)                                                                   \
  X(double, demo_share, 0.0)                                                                 \
  X(double, demo_rho_mean, 0.0)                                                              \
  X(double, demo_rho_max, 0.0)                                                               \
  X(double, demo_clipped, 0.0)                                                               \
  X(double, demo_ess, 0.0)                                                                   \
  X(double, demo_logp, 0.0)                                                                  \
  X(double, demo_z, 0.0)                                                                     \
  X(double, demo_loss_share, 0.0)                                                            \
  X(double, guide_coef, 0.0)   /* weight of the guide term in this update */                 \
  X(double, guide_loss, 0.0)   /* its BC loss over the labelled steps (before the weight) */ \
  X(double, guide_share, 0.0)  /* labelled steps / minibatch */                              \
  X(double, reward_scale, 1.0) /* 1 / sqrt(var + 1e-8) of the reward normaliser after */     \
  X(int64_t, ratio_limited, 0)                                                               \
  X(int, minibatch_steps, 0)                                                                 \
  X(int, epochs, 0)

struct PpoStats {
#define TP_PPO_STATS_DECLARE(type, name, init) type name = init;
  TP_PPO_STATS(TP_PPO_STATS_DECLARE)
#undef TP_PPO_STATS_DECLARE
  double seconds = 0, samples_per_s = 0;  // update only: epochs * batch / seconds
  double prepare_seconds = 0;             // normalising the batch and GAE, before the epochs
  std::vector<double> log_std;
  bool rnd_on = false;  // `rnd` holds this update's RND statistics
  RndStats rnd;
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
  // RND: the intrinsic head's V_old and targets (adv then already combines both advantages).
  const float* int_values = nullptr;
  const float* int_ret = nullptr;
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
  // With RND: the intrinsic rewards, their non-episodic GAE with the intrinsic head, the combined
  // advantage ext_coef * A_ext + int_coef * A_int, the intrinsic value loss and a predictor step
  // per minibatch.
  PpoStats update(const Rollout& ro);
  // The epochs of shuffled minibatches on a prepared batch.
  PpoStats train(const PpoBatch& batch);

  // True when update() needs Rollout::expert_actions (the guide term on every row).
  bool needs_expert_labels() const;

  // The options a schedule changes between updates (agent:set, anneal.KEY), by config key.
  static constexpr std::array<const char*, 4> kLiveOptions = {"lr", "ent_coef", "clip",
                                                              "guide_coef"};
  // Sets each live option present in `c`, read and range-checked by its own field declaration;
  // it takes effect from the next minibatch step (the guide term's decay keeps counting
  // updates). Marks the keys read, so the caller's c.reject_unknown() names any other key.
  void set(const Config& c);
  // The [lo, hi] its field declares for a live option.
  static std::pair<double, double> live_option_range(const char* key);

  // Everything needed to continue bit-identically: options, parameters, Adam moments and step,
  // normalisers, the minibatch RNG, the iteration counter, and caller-owned extras (e.g. the
  // rollout collector's and control mixer's states).
  std::vector<uint8_t> save(const std::map<std::string, std::vector<uint8_t>>& extras = {}) const;
  static std::unique_ptr<Ppo> load(const std::vector<uint8_t>& bytes, ThreadPool* pool,
                                   std::map<std::string, std::vector<uint8_t>>* extras = nullptr);
  void save_file(const std::string& path,
                 const std::map<std::string, std::vector<uint8_t>>& extras = {}) const;
  static std::vector<uint8_t> read_file(const std::string& path);

  // Data-parallel training: every rank holds a learner of the same definition and seed and
  // updates on its own rollout of the same size; each minibatch's gradient is averaged over the
  // ranks before the clip and the Adam step, so the parameters stay identical. The advantage
  // normalisation, the demonstrator term's self-normaliser and the normalisers' statistics are
  // taken over all ranks' rows. The default is the single-process communicator (every
  // collective a no-op, results as without it). Not owned; must outlive the learner. RND is
  // refused on more than one rank.
  void set_communicator(Communicator* comm);
  Communicator& communicator() const { return *comm_; }

  // Starts this learner from `from`'s network (a fine-tune under other options): its parameters,
  // observation statistics and reward scale; this learner keeps its own options, a fresh Adam and
  // its streams. The networks must have the same shape (sizes, layers, topology, heads), else
  // std::runtime_error says how they differ.
  void init_from(const Ppo& from);

  const Adam<float>& optimizer() const { return adam_; }
  const RewardNormalizer& reward_normalizer() const { return reward_norm_; }
  // The RND module, or null without `rnd`.
  Rnd* rnd() { return rnd_.get(); }
  const Rnd* rnd() const { return rnd_.get(); }

 private:
  void minibatch_step(const PpoBatch& b, const int* idx, int M, PpoStats& acc, double& kl_epoch);
  void old_policy_logp(const Rollout& ro);
  double global_norm();
  // Replaces the gradient by its mean over the ranks (data-parallel only).
  void average_gradients();
  // Sums `v` over the ranks in place (data-parallel only).
  void sum_over_ranks(std::span<double> v);
  void adam_step(double factor);
  double guide_weight() const;
  // Adds the guide term's gradient over the gm labelled rows (g_rows_, g_act_) to dmean (A x M)
  // and dlog_std, and its unweighted loss to acc.
  void add_guide(const float* mean, int M, double weight, float* dmean, float* dlog_std,
                 PpoStats& acc, int gm);

  PpoDef def_;
  int n_envs_;
  ThreadPool* pool_;
  Communicator* comm_ = &single_process();
  ActorCritic policy_;
  Adam<float> adam_;
  RewardNormalizer reward_norm_;
  Rng rng_;
  int64_t iteration_ = 0;
  PolicyLossWork work_;
  // Preallocated per-update and per-minibatch buffers.
  std::vector<float> obs_, rew_, adv_, ret_, logp_;
  std::vector<float> mb_obs_, mb_act_, mb_logp_, mb_val_, mb_adv_, mb_ret_, dmean_, dvalue_;
  std::vector<float> g_mean_, g_act_, g_dmean_, g_dls_;  // the guide term's labelled rows
  std::vector<int> g_rows_;
  std::vector<uint8_t> mb_demo_;
  std::vector<int> perm_;
  std::vector<double> partial_;
  std::vector<std::pair<size_t, size_t>> critic_ranges_;  // [begin, end) trained in warm-up
  std::unique_ptr<Rnd> rnd_;
  // RND's per-update and per-minibatch buffers.
  std::vector<float> int_rew_, int_val_, int_last_, int_adv_, int_ret_, last_norm_;
  std::vector<float> mb_ival_, mb_iret_, dint_;
};

}  // namespace tp
