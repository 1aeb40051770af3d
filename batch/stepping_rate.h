// How fast a batch of instances steps on its own: the environment's limit for training.
#pragma once

#include <cstdint>

#include "batch/builtin_policies.h"
#include "batch/vec_env.h"

namespace tp {

struct SteppingRate {
  int64_t steps = 0;            // instance-steps in the timed part
  double seconds = 0.0;         // its wall time
  double policy_seconds = 0.0;  // of which a demonstrator's actions (drawn inside the timing)
  double steps_per_s() const { return seconds > 0 ? double(steps) / seconds : 0.0; }
};

// Steps `env` for `seconds` after a short warm-up (caches, page faults, branch history), with a
// built-in policy's actions. Random and idle actions are drawn ahead of the timing into a ring of
// blocks long enough to avoid repetition effects, so only the environment is timed; the
// demonstrators read the state and act inside the timing (their time is policy_seconds).
SteppingRate measure_stepping_rate(VecEnv& env, BuiltinPolicy kind, uint64_t seed, double seconds);

}  // namespace tp
