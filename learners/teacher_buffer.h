// SAIL's teacher buffer: whole trajectories with their returns, seeded from the demonstrator,
// whose worst trajectory gives way to a better self-generated one.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "core/bytes.h"
#include "core/rng.h"
#include "learners/ddpg.h"
#include "learners/replay_buffer.h"

namespace tp {

// One trajectory, row-major per transition like ReplayBuffer's staging: obs -> act (scaled into
// [-1, 1]) -> (reward, next_obs, terminal). `ret` is its undiscounted return (the sum of its
// rewards in order, in double), the quantity trajectories are ranked by.
struct Trajectory {
  std::vector<float> obs, act, reward, next_obs;
  std::vector<uint8_t> terminal;
  double ret = 0.0;
  bool from_agent = false;  // self-generated (false: the demonstrator's)

  int64_t length() const { return int64_t(reward.size()); }
  void append(const float* o, const float* a, float r, const float* o2, bool term, int od, int ad);
  // The newest `length` transitions of `buffer` (an episode it has just committed), return summed.
  static Trajectory newest(const ReplayBuffer& buffer, int64_t length);
};

// At most `max_trajectories` trajectories of at most `capacity` transitions together. While fewer
// are held, every offered trajectory is taken (the demonstrations). Afterwards a trajectory is
// taken only when its return is strictly higher than the lowest return held, and it replaces the
// first trajectory (in slot order) with that lowest return: the rule of the SAIL reference
// (td3/sail.py: `episode_score > expert_scores[0]`, the sorted list's minimum). A trajectory that
// would push the total past `capacity` is refused (the agent sizes the buffer so that any
// `max_trajectories` episodes of the domain's time limit fit, so this only guards the invariant).
class TeacherBuffer {
 public:
  TeacherBuffer() = default;
  TeacherBuffer(int obs_dim, int act_dim, int max_trajectories, int64_t capacity);

  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  int max_trajectories() const { return max_; }
  int64_t capacity() const { return capacity_; }
  int trajectories() const { return int(traj_.size()); }
  int64_t size() const { return size_; }  // transitions
  const Trajectory& trajectory(int k) const { return traj_[size_t(k)]; }
  bool full() const { return trajectories() >= max_; }

  // The lowest return held and the slot of the first trajectory with it (-1 when empty).
  int worst() const;
  double worst_return() const;
  double mean_return() const;
  int from_agent() const;  // trajectories that are self-generated

  // Whether a trajectory of this return would be taken now (before building it).
  bool accepts(double ret) const { return !full() || (trajectories() > 0 && ret > worst_return()); }
  // Takes `t` by the rule above; true when it was taken (and, once full, replaced the worst).
  bool offer(Trajectory t);

  // Appends `count` uniformly drawn transitions (uniform over all held transitions, so a longer
  // trajectory is drawn from more often, as from the reference's transition ring) to rows
  // [first, first + count) of `out`.
  void sample(int first, int count, Rng& rng, DdpgBatch& out) const;
  // Observations and actions only (the discriminator's input), row-major.
  void sample_obs_act(int count, Rng& rng, float* obs, float* act) const;

  void save(ByteWriter& w) const;
  void load(ByteReader& r);

 private:
  // Slot and row of held transition k in [0, size()).
  std::pair<int, int64_t> locate(int64_t k) const;
  void index();  // recomputes the cumulative lengths

  int obs_dim_ = 0, act_dim_ = 0, max_ = 0;
  int64_t capacity_ = 0, size_ = 0;
  std::vector<Trajectory> traj_;
  std::vector<int64_t> end_;  // end_[k]: transitions held in slots [0, k]
};

}  // namespace tp
