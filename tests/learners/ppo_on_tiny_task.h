// A PPO learner, its collector and a control mixer on one of the tiny tasks (tests only).
#pragma once

#include <cstdint>
#include <memory>

#include "batch/control_mixer.h"
#include "batch/rollout.h"
#include "batch/vec_env.h"
#include "core/config.h"
#include "core/rng.h"
#include "learners/ppo.h"
#include "tiny_tasks.h"

namespace tp::testing {

// Everything one PPO run through the batched core needs; how a test collects is its own.
struct PpoOnTinyTask {
  std::unique_ptr<VecEnv> env;
  std::unique_ptr<Ppo> ppo;
  std::unique_ptr<RolloutCollector> collector;
  std::unique_ptr<ControlMixer> mixer;
  Rollout ro;

  PpoOnTinyTask(TinyKind kind, int n, const Config& c, int threads, double beta, uint64_t seed) {
    env = std::make_unique<VecEnv>(std::make_unique<TinyTask>(kind, n), seed, threads);
    PpoDef d = read_ppo_def(c, env->obs_dim(), env->act_dim());
    c.reject_unknown("test ppo");
    ppo = std::make_unique<Ppo>(d, n, &env->pool());
    collector = std::make_unique<RolloutCollector>(n, env->act_dim(), derive_seed(seed, 1));
    ControlMixerDef md;
    md.beta = beta;
    mixer = std::make_unique<ControlMixer>(env->spec(), n, derive_seed(seed, 2), md);
  }
};

}  // namespace tp::testing
