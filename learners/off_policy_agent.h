// The off-policy training agent: DDPG/TD3 collecting from the batched core into a replay buffer,
// with hindsight relabelling and a demonstration buffer (HER with demonstrations), one iteration
// at a time, and its checkpoint.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "batch/policy.h"
#include "batch/vec_env.h"
#include "core/config.h"
#include "core/fields.h"
#include "learners/ddpg.h"
#include "learners/demonstrations.h"
#include "learners/hindsight.h"
#include "learners/iteration_episodes.h"
#include "learners/off_policy_extension.h"
#include "learners/replay_buffer.h"

namespace tp {

// Collection and replay options: X(type, member, config key, default, lo, hi).
//   noise / random_eps  exploration: a Gaussian of std `noise` added to the mean action, and with
//                       probability random_eps a uniform action instead (the HER reference's
//                       noise_eps and random_eps; SB3's action noise is the first alone)
//   start_steps         uniformly random actions for the first start_steps env steps, and no
//                       update before them (SB3's learning_starts)
//   updates_per_step    gradient steps per env step collected (SB3 train_freq = gradient_steps
//                       = 1 is 1; the HER reference's 40 batches per 2 x 50 steps is 0.4)
//   target_sync         every_actor_step: a Polyak step after each actor update (SB3, CleanRL);
//                       per_iteration: one after each iteration's updates (the HER reference's
//                       once per cycle)
//   relabel_k           hindsight relabelling with the future strategy, k relabelled goals per
//                       real one (probability 1 - 1/(1 + k)); 0 = off; goal-conditioned domains
//   demo_episodes       demonstrator episodes collected into a demonstration buffer before the
//                       first update (Nair et al.: 100); each batch then draws demo_batch rows
//                       from it, relabelled like the rest, for the cloning loss and Q-filter
//   demo_resets         probability that an agent episode starts from a state of a demonstration
//                       episode (uniform over their steps, with that episode's goal) instead of a
//                       fresh reset: Nair et al.'s resets to demonstration states, which the
//                       released code never did (so 0 by default); needs demo_episodes
enum class TargetSync { every_actor_step, per_iteration };
inline std::span<const char* const> field_names(TargetSync) {
  static constexpr const char* names[] = {"every_actor_step", "per_iteration"};
  return names;
}

#define TP_OFF_POLICY_FIELDS(X)                                                 \
  X(int, buffer_size, "buffer_size", 1000000, 1, 1 << 30)                       \
  X(int, batch, "batch", 256, 1, 1 << 20)                                       \
  X(double, noise, "noise", 0.1, 0.0, 10.0)                                     \
  X(double, random_eps, "random_eps", 0.0, 0.0, 1.0)                            \
  X(int, start_steps, "start_steps", 0, 0, 1 << 30)                             \
  X(double, updates_per_step, "updates_per_step", 1.0, 0.0, 1e3)                \
  X(TargetSync, target_sync, "target_sync", TargetSync::every_actor_step, 0, 0) \
  X(int, relabel_k, "relabel_k", 0, 0, 64)                                      \
  X(int, demo_episodes, "demo_episodes", 0, 0, 1 << 20)                         \
  X(int, demo_batch, "demo_batch", 0, 0, 1 << 20)                               \
  X(double, demo_resets, "demo_resets", 0.0, 0.0, 1.0)                          \
  X(uint64_t, seed, "seed", 1, 0, INT64_MAX)

struct OffPolicyDef {
  DdpgDef ddpg;
  TP_OFF_POLICY_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(OffPolicyDef, TP_OFF_POLICY_FIELDS)

// The defaults of each named algorithm before the caller's options: "ddpg" (SB3/CleanRL's DDPG),
// "td3" (twin critics, policy_delay 2, target noise 0.2) and "her" (the HER reference with
// demonstrations: DDPG, (256, 256, 256), relabel_k 4, batch 1024 of which 128 demonstrations,
// 100 demonstration episodes, the cloning loss with the Q-filter; docs/learners.md).
OffPolicyDef off_policy_defaults(const std::string& algo);
// Reads every option of `c` over `d`'s values; the caller rejects unknown keys.
void read_off_policy_def(const Config& c, OffPolicyDef& d);

// Statistics of one iteration: X(type, name, initial value); with the update's (TP_DDPG_STATS,
// means over the iteration's updates) and the episodes finished during collection.
#define TP_OFF_POLICY_STATS(X)    \
  X(int64_t, iteration, 0)        \
  X(int64_t, env_steps, 0)        \
  X(int64_t, total_env_steps, 0)  \
  X(int64_t, demo_steps, 0)       \
  X(int64_t, updates, 0)          \
  X(int64_t, total_updates, 0)    \
  X(int64_t, buffer_size, 0)      \
  X(int64_t, demo_buffer_size, 0) \
  X(int64_t, demo_starts, 0)      \
  X(double, mean_reward, 0.0)     \
  X(double, collect_seconds, 0.0) \
  X(double, update_seconds, 0.0)  \
  X(double, wall_seconds, 0.0)    \
  X(double, samples_per_s, 0.0)   \
  X(double, update_samples_per_s, 0.0)

struct OffPolicyStats : IterationEpisodes {
#define TP_OFF_POLICY_DECLARE(type, name, init) type name = init;
  TP_OFF_POLICY_STATS(TP_OFF_POLICY_DECLARE)
#undef TP_OFF_POLICY_DECLARE
  DdpgStats update;
  std::vector<std::pair<std::string, double>> extension;  // an extension's statistics (SAIL)
};

template <class F>
void for_each_scalar(const OffPolicyStats& s, F&& f) {
#define TP_OFF_POLICY_VISIT(type, name, init) f(#name, s.name);
  TP_OFF_POLICY_STATS(TP_OFF_POLICY_VISIT)
#undef TP_OFF_POLICY_VISIT
  for_each_field(s.update, f);
  for_each_scalar(static_cast<const IterationEpisodes&>(s), f);
  for (const auto& [name, value] : s.extension) f(name.c_str(), value);
}

class OffPolicyAgent : public BatchPolicy {
 public:
  // A fresh agent for `env`, which must outlive it. The env's action box must be bounded.
  OffPolicyAgent(const OffPolicyDef& def, VecEnv& env);
  static std::unique_ptr<OffPolicyAgent> load(const std::vector<uint8_t>& checkpoint, VecEnv& env);

  const OffPolicyDef& def() const { return def_; }
  Ddpg& learner() { return *ddpg_; }
  const ReplayBuffer& buffer() const { return buffer_; }
  const ReplayBuffer* demo_buffer() const { return demo_.get(); }
  int64_t total_env_steps() const { return total_env_steps_; }
  int64_t iteration() const { return iteration_; }
  const DomainSpec& env_spec() const { return env_->spec(); }

  // Attaches an extension (learners/off_policy_extension.h; SAIL), which must outlive the agent's
  // iterate() calls; null detaches. Its state is not part of checkpoint().
  // demo_resets start from HER's demonstration buffer, which an extension replaces: refused.
  void set_extension(OffPolicyExtension* ext) {
    if (ext && def_.demo_resets > 0)
      throw ConfigError(
          "config key 'demo_resets' is HER's (its demonstration buffer); an "
          "extension such as SAIL keeps its own demonstrations");
    ext_ = ext;
  }
  OffPolicyExtension* extension() const { return ext_; }

  // Fills the demonstration buffer from a file's trajectories (learners/demonstrations.h) instead
  // of collecting demo_episodes from the scripted demonstrator: its first demo_episodes ones. No
  // env step is taken or counted. Refused with demo_resets (a file holds no simulator states), with
  // an extension, once demonstrations are held, and for a file that does not fit the env.
  void use_demonstrations(const Demonstrations& d, const std::string& path);

  // Collects `steps` env steps (a multiple of the instances; 0 = one per instance), then
  // round(steps * updates_per_step) updates once start_steps have been taken.
  OffPolicyStats iterate(int64_t steps);

  // BatchPolicy: the deterministic actor, mapped into the env's action box (noise ignored);
  // value = Q1(obs, pi(obs)); logp = 0.
  int obs_dim() const override { return env_->obs_dim(); }
  int act_dim() const override { return env_->act_dim(); }
  bool uses_noise() const override { return false; }
  void act(const float* obs, int n, const float* noise, bool deterministic, float* action,
           float* logp, float* value) override;
  void value(const float* obs, int n, float* value) override;

  // Everything to continue bit-identically: options, learner, buffers, streams, counters (not
  // the env: VecEnv::save_state). A "TPOFF1"-tagged, sealed checkpoint.
  std::vector<uint8_t> checkpoint() const;

  // n actions between the learner's space [-1, 1] and the env's box (to_scaled clamps).
  void to_env(const float* scaled, int n, float* out) const;
  void to_scaled(const float* env_act, int n, float* out) const;

 private:
  OffPolicyAgent() = default;
  void collect_demonstrations(OffPolicyStats& st);
  // Instance i's episode just ended: with probability demo_resets, continue it from a
  // demonstration state instead of the fresh reset. Returns whether it did.
  bool maybe_reset_to_demonstration(int i);
  GoalRewardFn goal_reward() const;

  OffPolicyDef def_;
  VecEnv* env_ = nullptr;
  std::unique_ptr<Ddpg> ddpg_;
  ReplayBuffer buffer_;
  std::unique_ptr<ReplayBuffer> demo_;
  // A state of a demonstration episode to start agent episodes from (demo_resets > 0 only).
  struct DemoState {
    std::vector<uint8_t> state;  // Domain::get_state
    std::vector<float> obs;
    int64_t step = 0;  // steps into its episode
  };
  std::vector<DemoState> demo_states_;
  std::vector<float> scale_, offset_;  // env action = offset + scale * a
  Rng explore_rng_, sample_rng_;
  int64_t total_env_steps_ = 0, iteration_ = 0, demo_steps_ = 0;
  DdpgBatch batch_;
  std::vector<float> obs_, act_, act_env_, next_;
  OffPolicyExtension* ext_ = nullptr;
};

// True when `bytes` start like an off-policy agent checkpoint.
bool looks_like_off_policy_checkpoint(const void* bytes, size_t size);

}  // namespace tp
