# batch/: the domain-independent batched core (VecEnv, thread pool, mixers, rollouts). Sees domains
# only through core/domain.h; callers construct them (engine/registry.h) and pass them in.
add_library(tp_batch STATIC
  thread_pool.cpp
  vec_env.cpp
  control_mixer.cpp
  reward_mixer.cpp
  rollout.cpp
  builtin_policies.cpp
  evaluate.cpp
  stepping_rate.cpp)
target_link_libraries(tp_batch PUBLIC tp_core Threads::Threads)
