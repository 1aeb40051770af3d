// The off-policy learners' replay memory: a struct-of-arrays ring of whole episodes, with the
// achieved goals hindsight relabelling samples from.
#pragma once

#include <cstdint>
#include <vector>

#include "core/bytes.h"
#include "core/rng.h"

namespace tp {

// Sizes of one buffer. Actions are stored as the learner sees them (scaled into [-1, 1]).
struct ReplayShape {
  int obs_dim = 0, act_dim = 0;
  int goal_dim = 0;      // > 0: every transition also keeps the goal achieved after it
  int instances = 1;     // environment instances feeding it (one staging row each)
  int64_t capacity = 0;  // transitions
};

// Transitions arrive per instance and enter the ring when their episode ends, as one contiguous
// run, so each stored transition knows how many of its episode's steps follow it (`left`):
// "future" goals are then (index + k) mod capacity for k in [0, left]. The ring overwrites its
// oldest transitions first, i.e. an episode's earliest ones, so the future of a stored transition
// is never overwritten before it is (the reference HER stores whole episodes for the same reason).
// An episode that is still running is not sampled; one longer than the capacity is refused.
//
// `next_obs` is the observation the step led to: at a time limit, the episode's true last
// observation (VecEnv::final_obs), never the next episode's first. `terminal` marks true terminal
// states only, so bootstrapping continues through time limits.
class ReplayBuffer {
 public:
  ReplayBuffer() = default;
  explicit ReplayBuffer(const ReplayShape& shape);

  const ReplayShape& shape() const { return shape_; }
  int64_t size() const { return size_; }          // transitions that can be sampled
  int64_t added() const { return added_; }        // transitions ever committed
  int64_t episodes() const { return episodes_; }  // episodes ever committed
  int64_t staged(int instance) const { return int64_t(stage_[instance].reward.size()); }

  // Instance i's step: obs -> act -> (reward, next_obs, terminal); achieved: the goal achieved
  // after it (goal_dim floats, or null without goals). `episode_end`: the step ended the
  // episode (terminal or time limit), which commits the instance's staged run to the ring.
  void add(int instance, const float* obs, const float* act, float reward, const float* next_obs,
           bool terminal, const float* achieved, bool episode_end);
  // Drops the instance's staged steps (its episode was abandoned, e.g. by an env reset).
  void discard_staged(int instance);

  // Ring index of stored transition k (0 = oldest), and uniform draws of such indices.
  int64_t index(int64_t k) const { return (head_ - size_ + k + shape_.capacity) % shape_.capacity; }
  int64_t sample_index(Rng& rng) const { return index(rng.uniform_int(0, size_ - 1)); }

  const float* obs(int64_t i) const { return &obs_[size_t(i) * shape_.obs_dim]; }
  const float* act(int64_t i) const { return &act_[size_t(i) * shape_.act_dim]; }
  const float* next_obs(int64_t i) const { return &next_obs_[size_t(i) * shape_.obs_dim]; }
  const float* achieved(int64_t i) const { return &achieved_[size_t(i) * shape_.goal_dim]; }
  float reward(int64_t i) const { return reward_[size_t(i)]; }
  bool terminal(int64_t i) const { return terminal_[size_t(i)] != 0; }
  int32_t left(int64_t i) const { return left_[size_t(i)]; }
  // The ring index `k` steps after i within i's episode (k <= left(i)).
  int64_t later(int64_t i, int64_t k) const { return (i + k) % shape_.capacity; }

  // Everything, staged steps included, so a resumed learner samples the same transitions.
  void save(ByteWriter& w) const;
  void load(ByteReader& r);

 private:
  struct Stage {  // one instance's running episode, row-major
    std::vector<float> obs, act, reward, next_obs, achieved;
    std::vector<uint8_t> terminal;
  };
  void commit(Stage& s);

  ReplayShape shape_;
  std::vector<float> obs_, act_, reward_, next_obs_, achieved_;
  std::vector<uint8_t> terminal_;
  std::vector<int32_t> left_;
  int64_t head_ = 0, size_ = 0, added_ = 0, episodes_ = 0;
  std::vector<Stage> stage_;
};

}  // namespace tp
