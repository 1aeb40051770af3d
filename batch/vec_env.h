// VecEnv: N instances of a domain stepped in parallel with auto-reset and per-instance seeds.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "batch/thread_pool.h"
#include "core/domain.h"

namespace tp {

// One finished episode, reported by the auto-reset.
struct EpisodeRecord {
  int instance = 0;
  int64_t episode = 0;  // per-instance episode counter (0 = first)
  double ret = 0.0;     // sum of rewards as returned by step()
  int64_t length = 0;
  bool terminated = false;   // false: ended by the time limit
  std::vector<double> info;  // DomainSpec::episode_keys order
};

// Buffers are preallocated and overwritten by every step. After step():
//   obs()        the observation each instance acts on next (for an instance whose episode just
//                ended, the first observation of its new episode);
//   final_obs()  for rows with terminated|truncated set, the last observation of the episode that
//                ended (so no action is ever dropped and bootstrapping stays possible);
//   reward(), terminated(), truncated()  of the step just taken;
//   achieved_goal()  goal-conditioned domains only ([N x goal_dim]): the goal each instance
//                achieved by the step just taken, read before an auto-reset (hindsight
//                relabelling needs the final state's, which the reset would replace).
// Instance i's episode k is seeded with derive_seed(seed, i, k): streams depend only on (seed, i).
class VecEnv {
 public:
  // Takes a constructed domain (engine/registry.h builds one by name); n = domain->size().
  VecEnv(std::unique_ptr<Domain> domain, uint64_t seed, int threads);

  const DomainSpec& spec() const { return domain_->spec(); }
  int size() const { return n_; }
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  uint64_t seed() const { return seed_; }
  int threads() const { return pool_.size(); }

  // Resets every instance to episode 0 of its stream (or a new base seed).
  void reset();
  void reset(uint64_t seed);
  // Resets chosen instances with explicit episode seeds (the counters are left alone).
  void reset(const std::vector<int>& ids, const std::vector<uint64_t>& seeds);

  // actions: [N x act_dim], row i for instance i.
  void step(const float* actions);

  // The deterministic demonstrator's actions for the current observations, [N x act_dim].
  void demonstrate(float* actions);

  const float* obs() const { return obs_.data(); }
  const float* final_obs() const { return final_obs_.data(); }
  const float* reward() const { return reward_.data(); }
  const uint8_t* terminated() const { return terminated_.data(); }
  const uint8_t* truncated() const { return truncated_.data(); }
  int goal_dim() const { return goal_dim_; }
  const float* achieved_goal() const { return achieved_goal_.data(); }
  int64_t episode_step(int i) const { return ep_len_[i]; }
  int64_t episode_index(int i) const { return ep_index_[i]; }

  // Episodes finished since the last call, in (step, instance) order.
  std::vector<EpisodeRecord> take_episodes();
  int64_t total_steps() const { return total_steps_; }

  // Whole-batch snapshot: every instance's domain state, the observation buffer and the episode
  // counters, so a checkpointed run resumes bit-identically.
  std::vector<uint8_t> save_state() const;
  void load_state(const std::vector<uint8_t>& bytes);
  // Puts instance i into a state saved earlier (Domain::get_state) `episode_step` steps into an
  // episode whose observation there was `obs`: the episode goes on from it, its return counted
  // from here. For starting episodes from demonstration states.
  void restore(int i, const std::vector<uint8_t>& domain_state, const float* obs,
               int64_t episode_step);

  Domain& domain() { return *domain_; }
  const Domain& domain() const { return *domain_; }
  ThreadPool& pool() { return pool_; }

 private:
  void step_range(int begin, int end, const float* actions);

  std::unique_ptr<Domain> domain_;
  int n_, obs_dim_, act_dim_, goal_dim_;
  uint64_t seed_;
  ThreadPool pool_;
  std::vector<float> obs_, final_obs_, reward_, achieved_goal_;
  std::vector<uint8_t> terminated_, truncated_;
  std::vector<double> ep_return_;
  std::vector<int64_t> ep_len_, ep_index_;
  std::vector<std::vector<EpisodeRecord>> finished_;  // per worker, merged in take_episodes()
  std::vector<EpisodeRecord> pending_;
  int64_t total_steps_ = 0;
};

}  // namespace tp
