// What a learner built on the off-policy agent adds to it (SAIL): its own demonstrations, a look
// at every episode the agent stores, work before each iteration's updates, the demonstration rows
// of every batch and the rewards the update learns from.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "batch/vec_env.h"
#include "core/rng.h"
#include "learners/ddpg.h"
#include "learners/replay_buffer.h"

namespace tp {

class OffPolicyAgent;

// The agent (learners/off_policy_agent.h) calls these from iterate(), in this order, when an
// extension is attached; without one it behaves exactly as before extensions existed. The
// extension's state is its own to save: the agent's checkpoint does not hold it.
class OffPolicyExtension {
 public:
  virtual ~OffPolicyExtension() = default;

  // Demonstrations are due (the agent's demo_episodes > 0) and none are held: collect them from
  // `env` before the agent's first step; returns the env steps taken (the agent counts them in
  // demo_steps, not in its own steps).
  virtual bool has_demonstrations() const = 0;
  virtual int64_t demonstrate(OffPolicyAgent& agent, VecEnv& env) = 0;
  // Instance `instance`'s episode has just entered `buffer` as its newest `length` transitions.
  virtual void episode_stored(const ReplayBuffer& buffer, int instance, int64_t length) = 0;
  // After the iteration's `steps` env steps, before its updates; `learning`: updates follow.
  virtual void before_updates(const ReplayBuffer& buffer, int64_t steps, bool learning) = 0;
  // How many of each batch's last rows the extension fills this iteration (of the agent's
  // demo_batch), and filling them; the rows are the batch's demonstration rows (DdpgBatch::demo).
  virtual int batch_rows(int demo_batch) const = 0;
  virtual void sample(int first, int count, Rng& rng, DdpgBatch& out) = 0;
  // Rewrites a drawn batch's rewards before the update learns from it.
  virtual void rewrite_rewards(DdpgBatch& batch) = 0;
  // Appends the iteration's statistics as (name, value) pairs.
  virtual void report(std::vector<std::pair<std::string, double>>& out) const = 0;
};

}  // namespace tp
