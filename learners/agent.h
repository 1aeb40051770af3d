// The training agent: PPO with its rollout collector, control mixer and reward hook, one iteration
// at a time, with its checkpoint and the behaviour-cloning warm start.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "core/config.h"
#include "learners/bc.h"
#include "learners/iteration_episodes.h"
#include "learners/ppo.h"
#include "learners/reward_hook.h"
#include "parallel/communicator.h"

namespace tp {

// One iteration: collect `steps` env steps (all instances together) with the agent in control
// of a share beta (the control mixer), let the reward hook rewrite the rewards, update PPO.
struct IterateDef {
  int64_t steps = 0;           // a multiple of the env's instances; 0 = 128 per instance
  ControlMixerDef mixer;       // variant and its options; mixer.beta is the agent's control share
  bool deterministic = false;  // mean actions on agent steps
  std::shared_ptr<RewardHook> reward;  // reward phasing (AIRL), or null
  double reward_beta = 1.0;            // R = R_f + (1 - reward_beta) R_d, with `reward` only
};

// The per-iteration statistics besides PPO's own (TP_PPO_STATS) and the episodes:
// X(type, name, initial value). Timings: collect_seconds holds env_seconds (stepping),
// policy_seconds (forward passes) and demo_seconds (demonstrator and mixer); reward_seconds is
// the reward hook (AIRL: discriminator training and relabelling); gae_seconds PPO's batch
// preparation and update_seconds its epochs.
#define TP_ITERATION_STATS(X)         \
  X(double, beta, 1.0)                \
  X(double, mean_reward, 0.0)         \
  X(int64_t, env_steps, 0)            \
  X(int64_t, total_env_steps, 0)      \
  X(int64_t, iteration, 0)            \
  X(double, collect_seconds, 0.0)     \
  X(double, env_seconds, 0.0)         \
  X(double, policy_seconds, 0.0)      \
  X(double, demo_seconds, 0.0)        \
  X(double, reward_seconds, 0.0)      \
  X(double, gae_seconds, 0.0)         \
  X(double, update_seconds, 0.0)      \
  X(double, wall_seconds, 0.0)        \
  X(double, samples_per_s, 0.0)       \
  X(double, collect_steps_per_s, 0.0) \
  X(double, update_samples_per_s, 0.0)

struct IterationStats : IterationEpisodes {
#define TP_DECLARE_FIELD(type, name, init) type name = init;
  TP_ITERATION_STATS(TP_DECLARE_FIELD)
#undef TP_DECLARE_FIELD
  PpoStats update;  // the PPO update (its timings are update_* above)
  // The reward hook's own statistics (RewardHook::report) and reward_beta, with a hook only.
  std::vector<std::pair<std::string, double>> reward;
};

// Calls f(name, value) for every scalar statistic: TP_ITERATION_STATS, TP_PPO_STATS, RND's
// (TP_RND_STATS, with RND only), mean_return and score when present, then the reward hook's.
// Integer fields keep their integer type.
template <class F>
void for_each_scalar(const IterationStats& s, F&& f) {
#define TP_VISIT_FIELD(type, name, init) f(#name, s.name);
  TP_ITERATION_STATS(TP_VISIT_FIELD)
#undef TP_VISIT_FIELD
  for_each_field(s.update, f);
  if (s.update.rnd_on) for_each_field(s.update.rnd, f);
  for_each_scalar(static_cast<const IterationEpisodes&>(s), f);
  for (const auto& [k, v] : s.reward) f(k.c_str(), v);
}

// Behaviour cloning of the env's scripted demonstrator (Algorithm 1's training on K_s).
struct BcWarmStartDef {
  int64_t steps = 0;  // demonstrator steps collected, a multiple of the instances; 0 = 256 each
  // A demonstrations file (learners/demonstrations.h) to clone instead of the scripted
  // demonstrator: its first `steps` transitions (all of them when steps is 0).
  std::string demo_file;
  BcDef bc;
};
struct BcWarmStartStats {
  BcStats bc;
  int64_t demo_episodes =
      0;  // demonstrator episodes finished during collection (or the file's used)
};

class Agent {
 public:
  // A fresh agent for `env`, which must outlive it. With a communicator of K > 1 ranks (not
  // owned, must outlive the agent) it is rank comm->rank() of a data-parallel learner: PPO
  // averages over the ranks, and the collector's and mixer's streams are the rank's own
  // (rank_seed), while the network starts from def.seed alike on every rank. Rank 0, and an agent
  // without a communicator, draw exactly the streams of a single-process run.
  Agent(const PpoDef& def, VecEnv& env, Communicator* comm = nullptr);
  // Continues from a checkpoint() made on an env of the same sizes (in a data-parallel run, the
  // one made by this rank).
  static std::unique_ptr<Agent> load(const std::vector<uint8_t>& checkpoint, VecEnv& env,
                                     Communicator* comm = nullptr);

  // Data-parallel: rank 0's learner (parameters, Adam, normalisers, minibatch stream) replaces
  // every other rank's, which keep their own collector and mixer streams. Collective; used after
  // a warm start that ran on rank 0 alone.
  void share_learner();

  // Starts the learner from the network of another agent's checkpoint (Ppo::init_from): a new
  // run that fine-tunes a trained policy under its own options.
  void init_from(const std::vector<uint8_t>& checkpoint);

  // The iteration options read from `c` (keys: steps, beta, mixer, block, fixed_rule,
  // demo_random_prob, demo_density, random_density, deterministic, reward_beta); options not
  // given keep this agent's current mixer settings. `reward` is set by the caller.
  IterateDef read_iterate_def(const Config& c, bool has_reward) const;
  IterationStats iterate(const IterateDef& def);

  BcWarmStartDef read_bc_def(const Config& c) const;
  BcWarmStartStats behaviour_clone(const BcWarmStartDef& def);

  // Everything to continue bit-identically: PPO, the collector's and mixer's streams, beta and
  // the env-step count (not the env itself: VecEnv::save_state).
  std::vector<uint8_t> checkpoint() const;
  void save_file(const std::string& path) const;

  Ppo& ppo() { return *ppo_; }
  const Ppo& ppo() const { return *ppo_; }
  ActorCritic& policy() { return ppo_->policy(); }
  VecEnv& env() { return *env_; }
  double beta() const { return mixer_def_.beta; }
  int64_t total_env_steps() const { return total_env_steps_; }

 private:
  Agent() = default;
  uint64_t mixer_seed() const;
  int rank() const { return ppo_->communicator().rank(); }
  // RND's observation statistics from `init_steps` uniformly random actions per instance (once,
  // before the first collection); returns the env steps taken.
  int64_t seed_rnd(Rnd& rnd);

  VecEnv* env_ = nullptr;
  std::unique_ptr<Ppo> ppo_;
  std::unique_ptr<RolloutCollector> collector_;
  std::unique_ptr<ControlMixer> mixer_;
  // The mixer's settings; its beta is the agent's control share (the one copy of it the agent
  // keeps; the mixer is told on every iteration).
  ControlMixerDef mixer_def_;
  uint64_t mixer_generation_ = 0;  // bumped whenever the mixer's kind changes (new streams)
  Rollout ro_;
  int64_t total_env_steps_ = 0;
};

// The trained policy of a checkpoint, to act on any number of instances of a domain with these
// observation and action sizes (throws if they differ). `pool` may be null.
std::shared_ptr<BatchPolicy> policy_from_checkpoint(const std::vector<uint8_t>& bytes, int obs_dim,
                                                    int act_dim, ThreadPool* pool);

// Reads a checkpoint file written by Agent::save_file (or Ppo::save_file).
std::vector<uint8_t> read_checkpoint_file(const std::string& path);
// True when `bytes` start like an agent checkpoint (rather than, say, a file name).
bool looks_like_checkpoint(const void* bytes, size_t size);

}  // namespace tp
