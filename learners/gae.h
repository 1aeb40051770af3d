// Generalised advantage estimation over [T x N] rollouts, cutting at episode ends.
#pragma once

#include <cstdint>

namespace tp {

// For each instance, backwards over t (learners.md §4.3):
//   next_v = 0 if terminated_t; final_values_t if truncated_t; else V(s_{t+1}) (last_values at
//   t = T - 1); delta_t = r_t + gamma * next_v - V(s_t); A_t = delta_t + gamma * lam * c_t *
//   A_{t+1} with c_t = 0 at any episode end; R_t = A_t + V(s_t).
// Demonstrator and agent steps form one stream; only episode ends cut it.
void compute_gae(int T, int N, const float* rewards, const float* values, const uint8_t* terminated,
                 const uint8_t* truncated, const float* final_values, const float* last_values,
                 double gamma, double lam, float* advantages, float* returns);

}  // namespace tp
