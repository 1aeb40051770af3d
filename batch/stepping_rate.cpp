// How fast a batch of instances steps on its own (the timing loop of `taskphase bench <domain>`).
#include "batch/stepping_rate.h"

#include <algorithm>
#include <chrono>
#include <vector>

namespace tp {

SteppingRate measure_stepping_rate(VecEnv& env, BuiltinPolicy kind, uint64_t seed, double seconds) {
  const int n = env.size(), ad = env.act_dim();
  auto policy = make_builtin_policy(kind, env.domain(), n, seed, &env.pool());
  const bool per_step =
      kind == BuiltinPolicy::demonstrator || kind == BuiltinPolicy::stochastic_demonstrator;
  const int blocks = kind == BuiltinPolicy::random ? 64 : 1;
  std::vector<float> acts(static_cast<size_t>(blocks) * n * ad, 0.0f), logp(n), value(n);
  if (!per_step)
    for (int b = 0; b < blocks; ++b)
      policy->act(env.obs(), n, nullptr, true, &acts[size_t(b) * n * ad], logp.data(),
                  value.data());
  using clock = std::chrono::steady_clock;
  auto run = [&](double limit) {
    SteppingRate r;
    const auto t0 = clock::now();
    int b = 0;
    for (;;) {
      float* block = &acts[static_cast<size_t>(b) * n * ad];
      if (per_step) {
        const auto d0 = clock::now();
        policy->act(env.obs(), n, nullptr, true, block, logp.data(), value.data());
        r.policy_seconds += std::chrono::duration<double>(clock::now() - d0).count();
      }
      env.step(block);
      r.steps += n;
      b = (b + 1) % blocks;
      if ((r.steps / n) % 8 == 0 &&
          std::chrono::duration<double>(clock::now() - t0).count() >= limit)
        break;
    }
    r.seconds = std::chrono::duration<double>(clock::now() - t0).count();
    return r;
  };
  run(std::min(0.5, seconds / 4));
  const SteppingRate r = run(seconds);
  (void)env.take_episodes();
  return r;
}

}  // namespace tp
