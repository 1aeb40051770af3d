// GAE(lambda) with termination and time-limit truncation kept apart.
#include "learners/gae.h"

#include <cstddef>

namespace tp {

void compute_gae(int T, int N, const float* rewards, const float* values, const uint8_t* terminated,
                 const uint8_t* truncated, const float* final_values, const float* last_values,
                 double gamma, double lam, float* advantages, float* returns) {
  for (int i = 0; i < N; ++i) {
    double next_adv = 0.0;
    for (int t = T - 1; t >= 0; --t) {
      const size_t k = size_t(t) * N + i;
      double next_v;
      if (terminated[k]) {
        next_v = 0.0;
      } else if (truncated[k]) {
        next_v = final_values[k];
      } else {
        next_v = t + 1 < T ? double(values[k + N]) : double(last_values[i]);
      }
      const bool ended = terminated[k] || truncated[k];
      const double delta = double(rewards[k]) + gamma * next_v - double(values[k]);
      const double adv = delta + (ended ? 0.0 : gamma * lam * next_adv);
      advantages[k] = static_cast<float>(adv);
      returns[k] = static_cast<float>(adv + double(values[k]));
      next_adv = adv;
    }
  }
}

}  // namespace tp
