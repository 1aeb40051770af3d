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

// One dimension of the clipped-action likelihood (Fujita & Maeda 2018, "Clipped action policy
// gradient"): the environment only sees clip(a, -1, 1), so an action on the box edge is the event
// "the sample fell beyond the edge", whose probability is a Gaussian tail, not a density. Edge
// actions are what scripted demonstrators mostly produce (full speed, full turn, fire), and their
// plain density vanishes as sigma shrinks, which is what drives log pi(a_demo) towards -inf.
// Returns the log-likelihood and writes its derivatives by the mean and by log sigma.
struct ClippedLogp {
  double logp, dmean, dlog_std;
};
inline constexpr double kActionEdge = 1.0;  // every domain's action box is [-1, 1]^A

// log Q(u) and phi(u)/Q(u) for the upper standard-normal tail Q(u) = P(X > u), stable for large u.
inline void normal_tail(double u, double& log_q, double& mills) {
  const double log_phi = -0.5 * u * u - kHalfLog2Pi;
  if (u < 25.0) {
    const double q = 0.5 * std::erfc(u / 1.4142135623730951);
    log_q = std::log(q);
  } else {  // asymptotic series; erfc underflows near u = 27
    const double u2 = u * u;
    log_q = log_phi - std::log(u) + std::log1p(-1.0 / u2 + 3.0 / (u2 * u2));
  }
  mills = std::exp(log_phi - log_q);
}

inline ClippedLogp clipped_logp_dim(double a, double mean, double log_std) {
  const double sigma = std::exp(log_std);
  double lq = 0, mills = 0;
  if (a >= kActionEdge) {
    const double u = (kActionEdge - mean) / sigma;
    normal_tail(u, lq, mills);
    return {lq, mills / sigma, u * mills};
  }
  if (a <= -kActionEdge) {
    const double v = (-kActionEdge - mean) / sigma;  // P(X < v) = Q(-v)
    normal_tail(-v, lq, mills);
    return {lq, -mills / sigma, -v * mills};
  }
  const double z = (a - mean) / sigma;
  return {-0.5 * z * z - log_std - kHalfLog2Pi, z / sigma, z * z - 1.0};
}

template <class S>
double clipped_logp(int d, const S* a, const S* mean, const S* log_std) {
  double lp = 0.0;
  for (int j = 0; j < d; ++j)
    lp += clipped_logp_dim(double(a[j]), double(mean[j]), double(log_std[j])).logp;
  return lp;
}

}  // namespace tp
