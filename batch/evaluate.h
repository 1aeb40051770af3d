// Evaluation: the first episode of each instance of a fresh batch, played by one policy.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "batch/builtin_policies.h"
#include "batch/policy.h"
#include "batch/vec_env.h"
#include "core/config.h"

namespace tp {

struct EvaluateDef {
  int episodes = 10;  // one instance per episode
  uint64_t seed = 1;  // the batch's seed: episode j is instance j's first episode
  int threads = 1;
  bool deterministic = true;  // learned policies: mean actions (else noise from the seed)
};

// Reads episodes, seed, threads and deterministic from `c` (threads defaults to
// `default_threads`).
EvaluateDef read_evaluate_def(const Config& c, int default_threads);

// Clamps n rows of actions into the box (learned policies sample outside it).
void clamp_actions(const BoxSpace& box, int n, float* actions);

// Plays `env` from its current state until every instance has finished its episode 0 and returns
// those episodes in instance order. `policy` acts for all instances at once; its actions are
// clamped into the box. With deterministic = false a policy that uses noise gets standard-normal
// draws from stream Rng::stream(seed, i, 0x4556) of instance i. Results never depend on the
// thread count or on how many episodes are played alongside.
std::vector<EpisodeRecord> play_first_episodes(VecEnv& env, BatchPolicy& policy, uint64_t seed,
                                               bool deterministic);

// Makes the policy for an evaluation env (e.g. a trained agent's, checked against its spaces).
using PolicyMaker = std::function<std::shared_ptr<BatchPolicy>(VecEnv& env)>;

struct Evaluation {
  std::vector<std::string> episode_keys;  // the domain's names of EpisodeRecord::info
  std::vector<EpisodeRecord> episodes;    // def.episodes of them, in instance order
};

// Makes the domain of the evaluation batch with n instances (the caller's choice of domain and
// options, e.g. through the engine's registry).
using DomainMaker = std::function<std::unique_ptr<Domain>(int n)>;

// Evaluates on a fresh batch of def.episodes instances from `domain`: a built-in policy, or the
// one `make_policy` returns.
Evaluation evaluate(const DomainMaker& domain, const EvaluateDef& def, BuiltinPolicy policy);
Evaluation evaluate(const DomainMaker& domain, const EvaluateDef& def,
                    const PolicyMaker& make_policy);

}  // namespace tp
