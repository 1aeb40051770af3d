// A stage that rewrites a rollout's learning rewards between collection and the policy update.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "batch/policy.h"
#include "batch/rollout.h"

namespace tp {

// Reward phasing plugs in here: AIRL trains its discriminator on the fresh rollout, computes the
// dense reward R_d for every step and mixes it with the target reward into Rollout::rewards
// (R = (1 - beta) R_d + R_f, or the random variant). The training agent (learners/agent.h) calls
// process() once per iteration, after collection and before computing advantages.
class RewardHook {
 public:
  virtual ~RewardHook() = default;
  virtual void process(Rollout& rollout, BatchPolicy& policy, double beta) = 0;
  // Appends the statistics of the last process() call as (name, value) pairs, so the agent can
  // report them without knowing the hook's type.
  virtual void report(std::vector<std::pair<std::string, double>>& /*out*/) const {}
};

}  // namespace tp
