// Demonstrations for AIRL: noise-free transitions of the deterministic demonstrator, or a file's.
#pragma once

#include <cstdint>
#include <vector>

#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "learners/demonstrations.h"

namespace tp {

// The demonstrator's transitions (s, a, s', terminated) held in a Rollout's [T x N] layout, so s'
// comes from Rollout::next_obs (the final observation where an episode ended) and needs no second
// copy of every observation. Actions are the demonstrator's, already in the action box, which is
// the space the policy's Gaussian is defined on; no random injection, no noise.
class ExpertBuffer {
 public:
  ExpertBuffer() = default;

  // Resets `env` and runs the demonstrator for ceil(transitions / N) steps on all N instances.
  static ExpertBuffer collect(VecEnv& env, int64_t transitions);
  // Demonstrations recorded elsewhere (e.g. one rank's share of a collected buffer): the
  // rollout's observations, actions and end flags are the demonstrator's transitions.
  static ExpertBuffer from_rollout(Rollout demonstrations);
  // A file's trajectories (learners/demonstrations.h) as one instance's consecutive episodes: a
  // [steps x 1] rollout whose trajectory ends are terminated or truncated as the file says.
  static ExpertBuffer from_demonstrations(const Demonstrations& d);

  // The default number of demonstration episodes (phasing.md §3.1): 50, but never fewer than
  // 50 x 1024 transitions. Tank (T = 20480): 50 whole games. Arm (T = 50): 1024 episodes, the
  // recommended 51,200 transitions (the code's 50 rollouts of 1024 steps) rather than 2,500.
  static int default_demos(int max_episode_steps);

  int64_t size() const { return static_cast<int64_t>(data_.T) * data_.N; }
  int obs_dim() const { return data_.obs_dim; }
  int act_dim() const { return data_.act_dim; }
  // Transition k is step t = k / N of instance i = k % N.
  const float* obs(int64_t k) const { return &data_.obs[static_cast<size_t>(k) * data_.obs_dim]; }
  const float* action(int64_t k) const {
    return &data_.actions[static_cast<size_t>(k) * data_.act_dim];
  }
  const float* next_obs(int64_t k) const {
    return data_.next_obs(static_cast<int>(k / data_.N), static_cast<int>(k % data_.N));
  }
  bool terminated(int64_t k) const { return data_.terminated[static_cast<size_t>(k)] != 0; }
  bool truncated(int64_t k) const { return data_.truncated[static_cast<size_t>(k)] != 0; }
  float reward(int64_t k) const { return data_.env_rewards[static_cast<size_t>(k)]; }

  const Rollout& data() const { return data_; }
  // Episodes completed during collection, and their mean return (the demonstrator's level).
  const std::vector<EpisodeRecord>& episodes() const { return data_.episodes; }
  double mean_episode_return() const;
  // Sum of every stored value in double, in storage order: a fingerprint that lets a reloaded
  // discriminator check it is paired with the same demonstrations. Summed once, when the
  // buffer is made (every AIRL checkpoint records it; the buffer never changes after).
  double checksum() const { return checksum_; }

 private:
  double sum_values() const;

  Rollout data_;
  double checksum_ = 0.0;
};

}  // namespace tp
