// Adam and the global gradient-norm clip, each a single pass over a flat parameter vector.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace tp {

struct AdamDef {
  double lr = 3e-4;
  double beta1 = 0.9, beta2 = 0.999;
  double eps = 1e-5;  // outside the square root, as in PyTorch
};

// Moments have the parameter vector's layout. step() may be called on disjoint element ranges
// (from several threads) as long as every range of one step uses the same step count: call
// begin_step() once, then update(begin, end) over a partition of the vector.
template <class S>
class Adam {
 public:
  Adam() = default;
  explicit Adam(size_t n) : m_(n, S(0)), v_(n, S(0)) {}

  size_t size() const { return m_.size(); }
  int64_t steps() const { return t_; }

  void begin_step(const AdamDef& def) {
    ++t_;
    def_ = def;
    bc1_ = 1.0 - std::pow(def.beta1, double(t_));
    bc2_ = 1.0 - std::pow(def.beta2, double(t_));
  }

  // theta <- theta - lr * (m / bc1) / (sqrt(v / bc2) + eps), with g scaled by grad_scale
  // (the clip factor) on the fly.
  void update(S* theta, const S* grad, double grad_scale, size_t begin, size_t end) {
    const S b1 = S(def_.beta1), b2 = S(def_.beta2), c1 = S(1.0 - def_.beta1),
            c2 = S(1.0 - def_.beta2);
    const S step = S(def_.lr / bc1_), inv_sqrt_bc2 = S(1.0 / std::sqrt(bc2_)), eps = S(def_.eps);
    const S scale = S(grad_scale);
    S* m = m_.data();
    S* v = v_.data();
    for (size_t i = begin; i < end; ++i) {
      const S g = grad[i] * scale;
      m[i] = b1 * m[i] + c1 * g;
      v[i] = b2 * v[i] + c2 * (g * g);
      theta[i] -= step * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps);
    }
  }

  void step(S* theta, const S* grad, double grad_scale, const AdamDef& def) {
    begin_step(def);
    update(theta, grad, grad_scale, 0, size());
  }

  const std::vector<S>& m() const { return m_; }
  const std::vector<S>& v() const { return v_; }
  std::vector<S>& m() { return m_; }
  std::vector<S>& v() { return v_; }
  void set_steps(int64_t t) { t_ = t; }

 private:
  std::vector<S> m_, v_;
  int64_t t_ = 0;
  AdamDef def_;
  double bc1_ = 1, bc2_ = 1;
};

// Sum of squares in double over [begin, end), with eight interleaved accumulators combined in a
// fixed order: vectorisable without -ffast-math, and the same bits for the same range every time.
template <class S>
double sum_squares(const S* g, size_t begin, size_t end) {
  double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t i = begin;
  for (; i + 8 <= end; i += 8)
    for (int k = 0; k < 8; ++k) acc[k] += double(g[i + k]) * double(g[i + k]);
  for (int k = 0; i < end; ++i, ++k) acc[k] += double(g[i]) * double(g[i]);
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

// PyTorch's clip_grad_norm_: factor min(1, max_norm / (norm + 1e-6)).
inline double clip_factor(double norm, double max_norm) {
  if (max_norm <= 0) return 1.0;
  const double f = max_norm / (norm + 1e-6);
  return f < 1.0 ? f : 1.0;
}

// Clips g in place; returns the pre-clip norm.
template <class S>
double clip_grad_norm(S* g, size_t n, double max_norm) {
  const double norm = std::sqrt(sum_squares(g, 0, n));
  const double f = clip_factor(norm, max_norm);
  if (f < 1.0)
    for (size_t i = 0; i < n; ++i) g[i] = S(double(g[i]) * f);
  return norm;
}

}  // namespace tp
