// The built-in policies of every domain (demonstrator, stochastic demonstrator, random, idle):
// the one definition used by evaluation, rendering and the benchmarks.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/policy.h"
#include "batch/thread_pool.h"
#include "core/domain.h"
#include "core/rng.h"

namespace tp {

enum class BuiltinPolicy { demonstrator, stochastic_demonstrator, random, idle };

// "demonstrator" | "stochastic_demonstrator" | "random" | "idle"; throws ConfigError otherwise.
BuiltinPolicy builtin_policy_from_name(const std::string& name);
const char* builtin_policy_name(BuiltinPolicy p);
bool is_builtin_policy_name(const std::string& name);
// "demonstrator | stochastic_demonstrator | random | idle", for messages and help texts.
const char* builtin_policy_names();

// A built-in policy acting for instances [0, n) of `domain`. Draws come from per-instance streams
// of `seed`, so instance i's actions depend only on (seed, i):
//   demonstrator             the domain's deterministic scripted demonstrator;
//   stochastic_demonstrator  the demonstrator with the domain's random injection, exactly the
//                            behaviour policy of temporal phasing (a ControlMixer at beta = 0);
//   random                   uniform over the action box, lo + (hi - lo) * u with u a float draw
//                            of stream Rng::stream(seed, i, 0x4556);
//   idle                     DomainSpec::idle_action ("do nothing") on every step.
// The demonstrators read the domain's state rather than `obs` and advance its script state, so
// they must be asked once per step for all n instances; with a pool they run on its threads in
// ranges aligned to Domain::chunk(). act() ignores `noise` and `deterministic`, writes actions
// inside the box, and zero log-probabilities and values (logp: the injection's density for the
// stochastic demonstrator).
std::unique_ptr<BatchPolicy> make_builtin_policy(BuiltinPolicy kind, Domain& domain, int n,
                                                 uint64_t seed, ThreadPool* pool = nullptr);

// One instance's action of the random and the idle policy, for a caller that drives a domain's
// instances itself (bench/arm_fidelity): exactly what those policies write for a row, the
// random one drawing act_dim floats from `rng`.
void random_action(const DomainSpec& spec, Rng& rng, float* out);
void idle_action(const DomainSpec& spec, float* out);

// The stochastic demonstrator with its random-action probability set to `demo_random_prob`
// instead of the domain's (0: the plain demonstrator's actions; 1: uniform over the box on every
// step). Throws ConfigError outside [0, 1].
std::unique_ptr<BatchPolicy> make_stochastic_demonstrator(Domain& domain, int n, uint64_t seed,
                                                          double demo_random_prob,
                                                          ThreadPool* pool = nullptr);

}  // namespace tp
