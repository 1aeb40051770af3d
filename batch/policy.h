// What the rollout collector needs from a learner: a batched stochastic actor and a critic.
#pragma once

#include <stdexcept>

namespace tp {

// Implemented by learners (e.g. PPO's actor-critic) and by the built-in policies
// (batch/builtin_policies.h). Rows are independent: row i's outputs depend
// only on row i's inputs, so results never depend on how many rows are evaluated together.
class BatchPolicy {
 public:
  virtual ~BatchPolicy() = default;
  virtual int obs_dim() const = 0;
  virtual int act_dim() const = 0;
  // obs: [n x obs_dim] raw observations (the policy applies its own normaliser).
  // noise: [n x act_dim] standard-normal draws supplied by the collector from per-instance streams.
  // Writes the unclipped sampled action (mean + std * noise), its log-probability and V(obs).
  // With deterministic = true the mean action is written and noise is ignored.
  virtual void act(const float* obs, int n, const float* noise, bool deterministic, float* action,
                   float* logp, float* value) = 0;
  // False for policies that ignore `noise` (the built-ins), so callers need not draw it.
  virtual bool uses_noise() const { return true; }
  // V(obs) only (used to bootstrap at truncations and at the rollout end).
  virtual void value(const float* obs, int n, float* value) = 0;
  // log pi(action | obs) of given (unclipped) actions under the current parameters, without
  // gradient (AIRL evaluates expert actions with it). Policies that cannot answer throw.
  virtual void log_prob(const float* /*obs*/, const float* /*action*/, int /*n*/, float* /*logp*/) {
    throw std::logic_error("this policy does not provide log_prob()");
  }
};

}  // namespace tp
