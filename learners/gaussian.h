// Diagonal Gaussian with a state-independent log-std: log-density, entropy and their gradients.
#pragma once

#include <cmath>

namespace tp {

inline constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 * log(2 pi)

// log pi(a | mean, log_std) summed over the d action dimensions; the action is the raw,
// unclipped sample, so the density is the plain Gaussian one and finite everywhere.
template <class S>
double gaussian_logp(int d, const S* a, const S* mean, const S* log_std) {
  double lp = 0.0;
  for (int j = 0; j < d; ++j) {
    const double z = (double(a[j]) - double(mean[j])) / std::exp(double(log_std[j]));
    lp += -0.5 * z * z - double(log_std[j]) - kHalfLog2Pi;
  }
  return lp;
}

// The same for every state: sum_j (1/2 + log(2 pi)/2 + log_std_j).
template <class S>
double gaussian_entropy(int d, const S* log_std) {
  double h = 0.0;
  for (int j = 0; j < d; ++j) h += 0.5 + kHalfLog2Pi + double(log_std[j]);
  return h;
}

}  // namespace tp
