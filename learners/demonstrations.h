// Demonstrations as whole trajectories: recorded from a domain's scripted demonstrator, or read
// from a user's .npz in imitation's trajectory layout, for AIRL, behaviour cloning and HER.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "batch/vec_env.h"

namespace tp {

// Trajectories concatenated. Trajectory j's steps are rows [start[j], start[j + 1]) of acts and
// rews; its observations are one row more, rows [start[j] + j, start[j + 1] + j + 1) of obs (the
// last is the observation its final step led to). Actions are the demonstrator's, in the env's
// action box. `achieved` (goal-conditioned domains) holds the achieved goal beside every
// observation row, or is empty.
struct Demonstrations {
  std::string domain;  // the domain recorded in the file ("" when it names none)
  int obs_dim = 0, act_dim = 0, goal_dim = 0;
  std::vector<float> obs, acts, rews, achieved;
  std::vector<uint8_t> terminal;  // per trajectory: ended by the task (not a time limit)
  std::vector<int64_t> start;     // trajectories + 1 entries, start[0] = 0

  int trajectories() const { return static_cast<int>(start.size()) - 1; }
  int64_t steps() const { return start.empty() ? 0 : start.back(); }
  int64_t length(int j) const { return start[size_t(j) + 1] - start[size_t(j)]; }
  // Step t of trajectory j: its observation s_t (t = length(j): the last one), action, reward.
  const float* obs_at(int j, int64_t t) const {
    return &obs[size_t(start[size_t(j)] + j + t) * obs_dim];
  }
  const float* achieved_at(int j, int64_t t) const {
    return &achieved[size_t(start[size_t(j)] + j + t) * goal_dim];
  }
  const float* act_at(int j, int64_t t) const {
    return &acts[size_t(start[size_t(j)] + t) * act_dim];
  }
  float rew_at(int j, int64_t t) const { return rews[size_t(start[size_t(j)] + t)]; }
  // Every value summed in double in storage order (a resumed AIRL checks its expert buffer's own
  // fingerprint, ExpertBuffer::checksum, not this one).
  double checksum() const;
};

// Plays env's scripted demonstrator on all its instances from a reset until `episodes` episodes
// have ended and returns the first `episodes` to end (by step, then instance).
Demonstrations record_demonstrations(VecEnv& env, const std::string& domain, int64_t episodes);

// imitation's .npz layout: obs, acts, rews, terminal and indices (where acts splits between
// trajectories; obs splits at indices + 1, 2, ...), plus `domain` and, for goal-conditioned
// domains, `achieved_goals` (one row per obs row). Written stored (uncompressed).
void write_demonstrations(const Demonstrations& d, const std::string& path);
// Reads and checks one (numpy.savez or savez_compressed; float32 or float64 values; `infos`
// ignored; `rews` optional, zeros when absent): shapes that agree, finite values. Throws
// std::runtime_error naming the file and what is wrong.
Demonstrations read_demonstrations(const std::string& path);
// The same from an archive in memory (`name` stands for the file in messages).
Demonstrations parse_demonstrations(const std::string& bytes, const std::string& name);
// Throws std::runtime_error unless `d` fits an env of this domain and these sizes (the goal
// dimension only when `need_goals`: HER relabels with the achieved goals).
void check_demonstrations_fit(const Demonstrations& d, const std::string& path,
                              const std::string& domain, int obs_dim, int act_dim, int goal_dim,
                              bool need_goals);

}  // namespace tp
