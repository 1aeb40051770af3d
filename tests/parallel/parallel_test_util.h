// Helpers of the data-parallel tests: splitting a rollout by instances, PPO configurations.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "batch/rollout.h"
#include "core/config.h"

namespace tp::testing {

// Instances [begin, begin + n) of `ro` as a rollout of its own (what one rank would have
// collected). Episode records and final observations are not carried: PPO does not read them.
inline Rollout slice_instances(const Rollout& ro, int begin, int n) {
  Rollout s;
  s.resize(ro.T, n, ro.obs_dim, ro.act_dim);
  const int od = ro.obs_dim, A = ro.act_dim;
  const bool expert = !ro.expert_actions.empty();
  if (expert) s.expert_actions.resize(size_t(ro.T) * n * A);
  for (int t = 0; t < ro.T; ++t)
    for (int i = 0; i < n; ++i) {
      const size_t src = size_t(t) * ro.N + begin + i, dst = size_t(t) * n + i;
      std::memcpy(&s.obs[dst * od], &ro.obs[src * od], sizeof(float) * od);
      std::memcpy(&s.actions[dst * A], &ro.actions[src * A], sizeof(float) * A);
      if (expert)
        std::memcpy(&s.expert_actions[dst * A], &ro.expert_actions[src * A], sizeof(float) * A);
      s.logp[dst] = ro.logp[src];
      s.values[dst] = ro.values[src];
      s.env_rewards[dst] = ro.env_rewards[src];
      s.rewards[dst] = ro.rewards[src];
      s.terminated[dst] = ro.terminated[src];
      s.truncated[dst] = ro.truncated[src];
      s.demo[dst] = ro.demo[src];
      s.final_values[dst] = ro.final_values[src];
    }
  for (int i = 0; i < n; ++i) {
    std::memcpy(&s.last_obs[size_t(i) * od], &ro.last_obs[size_t(begin + i) * od],
                sizeof(float) * od);
    s.last_values[i] = ro.last_values[begin + i];
  }
  return s;
}

// max |a - b| / max(max |b|, tiny): the error relative to the reference's scale.
inline double relative_max_diff(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0, scale = 1e-30;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    d = std::max(d, std::abs(double(a[i]) - double(b[i])));
    scale = std::max(scale, std::abs(double(b[i])));
  }
  return d / scale;
}

inline Config parallel_ppo_config(const std::string& topology, int minibatch, int epochs) {
  Config c;
  c.set("hidden", std::vector<double>{32, 32});
  c.set("lr", 1e-3);
  c.set("epochs", double(epochs));
  c.set("minibatch", double(minibatch));
  c.set("seed", 3.0);
  c.set("topology", topology);
  return c;
}

}  // namespace tp::testing
