// SAIL's discriminator: a tanh MLP scoring (state, action) pairs as the teacher's, its loss (binary
// cross-entropy, a Bernoulli-entropy bonus and a gradient penalty) and the imitation reward.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "learners/mlp.h"

namespace tp {

// The imitation reward of a transition whose logit is `logit`: -log(1 - D + 1e-8) with
// D = sigmoid(logit) the probability that the transition is the teacher's (the reference's
// get_imitate_reward outside its 'airl' mode, td3/sail.py). Bounded by -log(1e-8) = 18.4.
inline double imitation_reward(double logit) {
  const double d =
      logit >= 0 ? 1.0 / (1.0 + std::exp(-logit)) : std::exp(logit) / (1.0 + std::exp(logit));
  return -std::log(1.0 - d + 1e-8);
}

// One loss evaluation (the statistics are read from the forward pass, before any step).
struct SailDiscLoss {
  double total = 0;                           // what the gradient is of
  double bce_agent = 0, bce_teacher = 0;      // mean BCE of each side (labels 0 and 1)
  double entropy = 0;                         // mean Bernoulli entropy over both sides
  double penalty = 0;                         // gp_coef * mean (|grad_x logit| - 1)^2
  double acc_agent = 0, acc_teacher = 0;      // D < 0.5 on the agent's, D > 0.5 on the teacher's
  double logit_agent = 0, logit_teacher = 0;  // mean logits
};

// Input: a column per transition, the (normalised) observation followed by the action (in [-1,
// 1]); output: one logit. Hidden layers tanh, the output affine (the reference's
// DiscriminatorCalssifier, gail/adversary.py: two tanh layers of 256). Parameters in MlpShape's
// layout. Templated on the scalar so the gradient check runs in double. `precision` is how a float
// discriminator's products run, the penalty's included (learners/gemm.h); a double one's are
// Eigen's.
//
// loss = mean_agent softplus(x) + mean_teacher softplus(-x) - ent_coef * mean_both H(x)
//        + gp_coef * mean_j (|d x / d input at inter_j| - 1)^2,
// H(x) = softplus(x) - x sigmoid(x) the entropy of Bernoulli(sigmoid(x)). The penalty's gradient
// goes through the input gradient itself (double backpropagation, written out layer by layer).
template <class S>
class SailDiscriminator {
 public:
  SailDiscriminator() = default;
  SailDiscriminator(int in, const std::vector<int>& hidden, Precision precision = Precision::fp32);

  const MlpShape& shape() const { return net_.shape(); }
  Precision precision() const { return net_.precision(); }
  int in() const { return shape().in; }
  std::vector<S>& params() { return params_; }
  const std::vector<S>& params() const { return params_; }
  const std::vector<S>& grads() const { return grads_; }

  // Glorot-uniform weights and zero biases (TensorFlow's fully_connected defaults, which the
  // reference's layers use).
  void init(uint64_t seed);

  // Logits of the n columns of x (in x n); valid until the next call.
  const S* logits(const S* x, int n);

  // The loss on x = M agent columns then M teacher columns (in x 2M), the penalty at the M columns
  // of `inter` (in x M); its gradient is written into grads().
  SailDiscLoss loss_and_grad(const S* x, int M, const S* inter, double ent_coef, double gp_coef);

 private:
  // Adds gp_coef * mean (|grad|-1)^2's parameter gradient at `inter` into grads_; returns it.
  double penalty(const S* inter, int M, double gp_coef);

  Mlp<S> net_, gp_net_;
  std::vector<S> params_, grads_, dl_;
  // The penalty's scratch: per hidden layer, d logit / d output, d logit / d pre-activation and
  // the adjoint injected into the forward pass; the input gradient and the running adjoints.
  std::vector<std::vector<S>> gout_, din_, ainj_;
  std::vector<S> g0_, gbar_, dbar_, zbar_, zbar_next_, tmp_, gp_;
};

extern template class SailDiscriminator<float>;
extern template class SailDiscriminator<double>;

}  // namespace tp
