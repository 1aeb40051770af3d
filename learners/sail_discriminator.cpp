// SailDiscriminator: the cross-entropy and entropy terms through Mlp's backward pass, and the
// gradient penalty by backpropagating through the input gradient's own backward pass.
#include "learners/sail_discriminator.h"

#include <Eigen/Core>

#include <algorithm>
#include <stdexcept>
#include <type_traits>

#include "core/rng.h"
#include "learners/gemm.h"

namespace tp {
namespace {

double softplus_d(double x) {
  return std::max(x, 0.0) + std::log1p(std::exp(-std::fabs(x)));
}
double sigmoid_d(double x) {
  if (x >= 0) return 1.0 / (1.0 + std::exp(-x));
  const double e = std::exp(x);
  return e / (1.0 + e);
}

// C = op(A) op(B), column-major (as sgemm); Eigen for double, the project's gemm in precision p
// for float.
template <class S>
void gemm(Precision p, bool ta, bool tb, int m, int n, int k, const S* a, int lda, const S* b,
          int ldb, S* c, int ldc) {
  if constexpr (std::is_same_v<S, float>) {
    tp::gemm(p, ta, tb, m, n, k, a, lda, b, ldb, c, ldc);
  } else {
    using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
    using Stride = Eigen::OuterStride<>;
    Eigen::Map<const Mat, 0, Stride> A(a, ta ? k : m, ta ? m : k, Stride(lda));
    Eigen::Map<const Mat, 0, Stride> B(b, tb ? n : k, tb ? k : n, Stride(ldb));
    Eigen::Map<Mat, 0, Stride> C(c, m, n, Stride(ldc));
    if (ta && tb) {
      C.noalias() = A.transpose() * B.transpose();
    } else if (ta) {
      C.noalias() = A.transpose() * B;
    } else if (tb) {
      C.noalias() = A * B.transpose();
    } else {
      C.noalias() = A * B;
    }
  }
}

}  // namespace

template <class S>
SailDiscriminator<S>::SailDiscriminator(int in, const std::vector<int>& hidden, Precision precision)
    : net_(MlpShape{in, hidden, 1, Activation::tanh, false}, precision),
      gp_net_(MlpShape{in, hidden, 1, Activation::tanh, false}, precision) {
  if (in < 1 || hidden.empty())
    throw std::invalid_argument("SAIL discriminator: needs inputs and at least one hidden layer");
  params_.assign(net_.shape().param_count(), S(0));
  grads_.assign(params_.size(), S(0));
}

template <class S>
void SailDiscriminator<S>::init(uint64_t seed) {
  const MlpShape& sh = shape();
  std::fill(params_.begin(), params_.end(), S(0));
  for (int l = 0; l < sh.layers(); ++l) {
    const int ni = sh.layer_in(l), no = sh.layer_out(l);
    const double limit = std::sqrt(6.0 / double(ni + no));
    Rng rng = Rng::stream(seed, 0x5341494C, uint64_t(l));
    S* w = params_.data() + sh.weight_offset(l);
    for (int k = 0; k < no * ni; ++k) w[k] = S(rng.uniform(-limit, limit));
  }
}

template <class S>
const S* SailDiscriminator<S>::logits(const S* x, int n) {
  net_.forward(params_.data(), x, n);
  return net_.output();
}

template <class S>
SailDiscLoss SailDiscriminator<S>::loss_and_grad(const S* x, int M, const S* inter, double ent_coef,
                                                 double gp_coef) {
  if (M < 1) throw std::invalid_argument("SAIL discriminator: empty batch");
  const int n = 2 * M;
  net_.forward(params_.data(), x, n);
  const S* logit = net_.output();
  SailDiscLoss L;
  dl_.resize(size_t(n));
  const double w = 1.0 / M, we = ent_coef / n;
  for (int j = 0; j < n; ++j) {
    const double z = double(logit[j]), p = sigmoid_d(z);
    const bool teacher = j >= M;
    const double bce = teacher ? softplus_d(-z) : softplus_d(z);
    const double h = softplus_d(z) - z * p;
    (teacher ? L.bce_teacher : L.bce_agent) += w * bce;
    (teacher ? L.logit_teacher : L.logit_agent) += w * z;
    (teacher ? L.acc_teacher : L.acc_agent) += w * ((teacher ? p > 0.5 : p < 0.5) ? 1.0 : 0.0);
    L.entropy += h / n;
    // d/dz: the BCE's sigmoid(z) - label, and -ent_coef * dH/dz = ent_coef * z p (1 - p).
    dl_[size_t(j)] = S(w * (p - (teacher ? 1.0 : 0.0)) + we * z * p * (1.0 - p));
  }
  net_.backward(params_.data(), grads_.data(), x, n, dl_.data(), nullptr);
  L.total = L.bce_agent + L.bce_teacher - ent_coef * L.entropy;
  if (gp_coef > 0) {
    L.penalty = penalty(inter, M, gp_coef);
    L.total += L.penalty;
  }
  return L;
}

// Notation: layer l maps A_{l-1} (A_{-1} = the input) to A_l = tanh(W_l A_{l-1} + b_l) for the
// H hidden layers and to the logit W_H A_{H-1} + b_H. The input gradient, per column:
//   Gout_{H-1} = W_H^T,  Din_l = Gout_l * (1 - A_l^2),  Gout_{l-1} = W_l^T Din_l,
//   G0 = W_0^T Din_0.
// P = c sum_j (|G0_j| - 1)^2 with c = gp_coef / M. Reverse mode through that pass, from G0 up:
//   dW_l += Din_l Gbar_in^T,  Dbar = W_l Gbar_in,  Gbar_out_l = Dbar * (1 - A_l^2),
//   Ainj_l = -2 Dbar * Gout_l * A_l  (Din_l's dependence on A_l),
//   dW_H += the row sums of Gbar_out_{H-1},
// and then through the forward pass from the top down, where the activations received Ainj:
//   Abar_l = Ainj_l + W_{l+1}^T Zbar_{l+1},  Zbar_l = Abar_l * (1 - A_l^2),
//   dW_l += Zbar_l A_{l-1}^T,  db_l += row sums of Zbar_l  (the logit itself is not in P).
template <class S>
double SailDiscriminator<S>::penalty(const S* inter, int M, double gp_coef) {
  const MlpShape& sh = shape();
  const int H = sh.layers() - 1;
  const S* P = params_.data();
  const Precision prec = precision();
  std::vector<S>& gp = gp_;
  gp.assign(params_.size(), S(0));
  gp_net_.forward(P, inter, M);
  gout_.resize(size_t(H));
  din_.resize(size_t(H));
  ainj_.resize(size_t(H));
  auto A = [&](int l) { return l < 0 ? inter : gp_net_.layer_output(l); };
  // The input gradient's backward pass.
  for (int l = H - 1; l >= 0; --l) {
    const int no = sh.layer_out(l);
    std::vector<S>& g = gout_[size_t(l)];
    g.resize(size_t(no) * M);
    if (l == H - 1) {
      const S* wH = P + sh.weight_offset(H);
      for (int j = 0; j < M; ++j) std::copy(wH, wH + no, g.begin() + size_t(j) * no);
    } else {
      const int no1 = sh.layer_out(l + 1);
      gemm<S>(prec, true, false, no, M, no1, P + sh.weight_offset(l + 1), no1,
              din_[size_t(l + 1)].data(), no1, g.data(), no);
    }
    std::vector<S>& d = din_[size_t(l)];
    d.resize(g.size());
    const S* a = A(l);
    for (size_t k = 0; k < g.size(); ++k) d[k] = g[k] * (S(1) - a[k] * a[k]);
  }
  const int in = sh.in, n0 = sh.layer_out(0);
  g0_.resize(size_t(in) * M);
  gemm<S>(prec, true, false, in, M, n0, P + sh.weight_offset(0), n0, din_[0].data(), n0, g0_.data(),
          in);
  // The penalty and its adjoint at G0.
  double pen = 0;
  const double c = gp_coef / M;
  gbar_.resize(g0_.size());
  for (int j = 0; j < M; ++j) {
    const S* g = &g0_[size_t(j) * in];
    double sq = 0;
    for (int k = 0; k < in; ++k) sq += double(g[k]) * double(g[k]);
    const double norm = std::sqrt(sq);
    pen += (norm - 1.0) * (norm - 1.0);
    const double s = norm > 0 ? 2.0 * c * (norm - 1.0) / norm : 0.0;
    for (int k = 0; k < in; ++k) gbar_[size_t(j) * in + k] = S(s * double(g[k]));
  }
  // Up through the input gradient's pass.
  for (int l = 0; l < H; ++l) {
    const int ni = sh.layer_in(l), no = sh.layer_out(l);
    tmp_.resize(size_t(no) * ni);
    gemm<S>(prec, false, true, no, ni, M, din_[size_t(l)].data(), no, gbar_.data(), ni, tmp_.data(),
            no);
    S* dW = gp.data() + sh.weight_offset(l);
    for (size_t k = 0; k < tmp_.size(); ++k) dW[k] += tmp_[k];
    dbar_.resize(size_t(no) * M);
    gemm<S>(prec, false, false, no, M, ni, P + sh.weight_offset(l), no, gbar_.data(), ni,
            dbar_.data(), no);
    const S* a = A(l);
    const std::vector<S>& g = gout_[size_t(l)];
    std::vector<S>& inj = ainj_[size_t(l)];
    inj.resize(dbar_.size());
    gbar_.resize(dbar_.size());
    for (size_t k = 0; k < dbar_.size(); ++k) {
      inj[k] = S(-2) * dbar_[k] * g[k] * a[k];
      gbar_[k] = dbar_[k] * (S(1) - a[k] * a[k]);
    }
  }
  {
    const int nH = sh.layer_in(H);
    S* dWH = gp.data() + sh.weight_offset(H);
    for (int j = 0; j < M; ++j)
      for (int k = 0; k < nH; ++k) dWH[k] += gbar_[size_t(j) * nH + k];
  }
  // Down through the forward pass.
  for (int l = H - 1; l >= 0; --l) {
    const int ni = sh.layer_in(l), no = sh.layer_out(l);
    zbar_.assign(ainj_[size_t(l)].begin(), ainj_[size_t(l)].end());
    if (l + 1 < H) {
      const int no1 = sh.layer_out(l + 1);
      tmp_.resize(size_t(no) * M);
      gemm<S>(prec, true, false, no, M, no1, P + sh.weight_offset(l + 1), no1, zbar_next_.data(),
              no1, tmp_.data(), no);
      for (size_t k = 0; k < zbar_.size(); ++k) zbar_[k] += tmp_[k];
    }
    const S* a = A(l);
    for (size_t k = 0; k < zbar_.size(); ++k) zbar_[k] *= S(1) - a[k] * a[k];
    tmp_.resize(size_t(no) * ni);
    gemm<S>(prec, false, true, no, ni, M, zbar_.data(), no, A(l - 1), ni, tmp_.data(), no);
    S* dW = gp.data() + sh.weight_offset(l);
    for (size_t k = 0; k < tmp_.size(); ++k) dW[k] += tmp_[k];
    S* db = gp.data() + sh.bias_offset(l);
    for (int j = 0; j < M; ++j)
      for (int k = 0; k < no; ++k) db[k] += zbar_[size_t(j) * no + k];
    zbar_next_.swap(zbar_);
  }
  for (size_t k = 0; k < grads_.size(); ++k) grads_[k] += gp[k];
  return gp_coef * pen / M;
}

template class SailDiscriminator<float>;
template class SailDiscriminator<double>;

}  // namespace tp
