// Multilayer perceptron over a block of a flat parameter vector, with preallocated buffers.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "learners/gemm.h"
#include "learners/memory.h"

namespace tp {

enum class Activation { tanh, relu };

inline std::span<const char* const> field_names(Activation) {  // core/fields.h
  static constexpr const char* names[] = {"tanh", "relu"};
  return names;
}

// Layer sizes of one network: in -> hidden[0] -> ... -> out. Hidden layers apply the activation;
// the output layer is affine unless activate_output is set (a shared trunk's last layer).
// Parameter layout inside the network's block, layer by layer: W (out x in, column-major), then b.
struct MlpShape {
  int in = 0;
  std::vector<int> hidden;
  int out = 0;
  Activation act = Activation::tanh;
  bool activate_output = false;

  int layers() const { return static_cast<int>(hidden.size()) + 1; }
  int layer_in(int l) const { return l == 0 ? in : hidden[l - 1]; }
  int layer_out(int l) const { return l + 1 == layers() ? out : hidden[l]; }
  bool layer_activated(int l) const { return l + 1 < layers() || activate_output; }
  size_t weight_offset(int l) const {
    size_t off = 0;
    for (int k = 0; k < l; ++k) off += size_t(layer_out(k)) * (layer_in(k) + 1);
    return off;
  }
  size_t bias_offset(int l) const { return weight_offset(l) + size_t(layer_out(l)) * layer_in(l); }
  size_t param_count() const { return weight_offset(layers()); }
  int widest() const {
    int w = in > out ? in : out;
    for (int h : hidden) w = h > w ? h : w;
    return w;
  }
  // Matrix-multiply FLOPs per sample (2 per multiply-add).
  double forward_flops() const {
    double f = 0;
    for (int l = 0; l < layers(); ++l) f += 2.0 * layer_in(l) * layer_out(l);
    return f;
  }
  // The same for backward(): every layer's weight gradient and every input gradient but the
  // first layer's unless `input_grad`.
  double backward_flops(bool input_grad) const {
    return 2.0 * forward_flops() - (input_grad ? 0.0 : 2.0 * layer_in(0) * layer_out(0));
  }
};

// Activations are column-major features x batch, so sample j is column j and a layer is one
// product. Only post-activation outputs are kept: tanh' = 1 - y^2 and relu' = [y > 0] are read off
// them in the backward pass, fused with the product that needs them.
template <class S>
class Mlp {
 public:
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using MapM = Eigen::Map<Mat>;
  using CMapM = Eigen::Map<const Mat>;
  using VecS = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  using MapV = Eigen::Map<VecS>;
  using CMapV = Eigen::Map<const VecS>;

  Mlp() = default;
  // `precision` is how a float network's products run (learners/gemm.h); a double network's are
  // Eigen's, in double.
  explicit Mlp(const MlpShape& shape, Precision precision = Precision::fp32)
      : shape_(shape), precision_(precision) {
    check_precision(precision);
  }

  const MlpShape& shape() const { return shape_; }
  Precision precision() const { return precision_; }
  int capacity() const { return capacity_; }

  // Grows the buffers to hold n samples. Outside the hot path; never shrinks.
  void reserve(int n) {
    if (n <= capacity_) return;
    acts_.resize(shape_.layers());
    for (int l = 0; l < shape_.layers(); ++l) {
      acts_[l].resize(shape_.layer_out(l), n);
      advise_hugepages(acts_[l].data(), sizeof(S) * acts_[l].size());
    }
    capacity_ = n;
  }

  // x: in x n. Output (out x n) is output() afterwards.
  void forward(const S* params, const S* x, int n) {
    reserve(n);
    const S* in = x;
    for (int l = 0; l < shape_.layers(); ++l) {
      layer(params, l, in, acts_[l].data(), n);
      in = acts_[l].data();
    }
    evaluated_ = false;
    trained_cols_ = n;
  }

  // forward()'s outputs (up to the last bits: the BLAS picks its kernels by a product's shape;
  // deterministic, since the blocks depend only on n and the network), computed in blocks of
  // columns whose activations stay in the core's cache instead of streaming a
  // (width x n) matrix through memory per layer: 1.3x on the (512, 512) tank network at batch
  // 20480 (docs/benchmarks.md). No backward() may follow (the hidden activations are those of
  // the last block only).
  void evaluate(const S* params, const S* x, int n) {
    const size_t column_bytes = sizeof(S) * size_t(shape_.widest());
    if (column_bytes * size_t(n) <= kEvalCacheBytes) {
      forward(params, x, n);
      return;
    }
    const int block = std::max<int>(64, int(kEvalCacheBytes / 2 / column_bytes));
    if (eval_out_.cols() < n) {
      eval_out_.resize(shape_.out, n);
      advise_hugepages(eval_out_.data(), sizeof(S) * eval_out_.size());
    }
    if (eval_[0].cols() < block)
      for (auto& m : eval_) m.resize(shape_.widest(), block);
    const int L = shape_.layers();
    for (int j0 = 0; j0 < n; j0 += block) {
      const int nb = std::min(block, n - j0);
      const S* in = x + size_t(j0) * shape_.in;
      for (int l = 0; l < L; ++l) {
        S* y = l + 1 == L ? eval_out_.data() + size_t(j0) * shape_.out : eval_[l & 1].data();
        layer(params, l, in, y, nb);
        in = y;
      }
    }
    evaluated_ = true;
    trained_cols_ = 0;
  }

  const S* output() const { return evaluated_ ? eval_out_.data() : acts_.back().data(); }
  S* output() { return evaluated_ ? eval_out_.data() : acts_.back().data(); }
  const S* layer_output(int l) const { return acts_[l].data(); }

  // Gradients of a loss with respect to this network's parameters (written, not accumulated)
  // and optionally its input, given dout = dL/d(output) (out x n) and the inputs of the last
  // forward(). dout is overwritten (it becomes the output layer's dZ).
  void backward(const S* params, S* grads, const S* x, int n, S* dout, S* dx) {
    if (n > trained_cols_)
      throw std::logic_error("Mlp::backward: batch larger than the last forward()'s");
    if (scratch_[0].cols() < n) {
      int w = 1;
      for (int l = 1; l < shape_.layers(); ++l) w = std::max(w, shape_.layer_in(l));
      for (auto& m : scratch_) {
        m.resize(w, capacity_);
        advise_hugepages(m.data(), sizeof(S) * m.size());
      }
    }
    S* dz = dout;  // dL/d(pre-activation) of layer l, no x n
    const int L = shape_.layers();
    // The bias gradient (row sums of dZ) is accumulated in the same pass that forms dZ.
    derivative_and_bias_grad(L - 1, dz, n, shape_.layer_activated(L - 1),
                             grads + shape_.bias_offset(L - 1));
    int ping = 0;
    for (int l = L - 1; l >= 0; --l) {
      const int ni = shape_.layer_in(l), no = shape_.layer_out(l);
      const S* in = l == 0 ? x : acts_[l - 1].data();
      CMapM X(in, ni, n);
      CMapM dZ(dz, no, n);
      MapM dW(grads + shape_.weight_offset(l), no, ni);
      // bf16: dZ is rounded once for both of its products, and the layer's input as the
      // forward pass rounded it (the first layer's again: its input is the caller's).
      bool dz_rounded = false;
      if constexpr (std::is_same_v<S, float>) {
        if (rounds(no, ni, n)) {
          round_to_bf16(dZ.data(), no, n, no, dz16_);
          dz_rounded = true;
          if (l == 0) round_to_bf16(x, ni, n, ni, x16_[0]);
          gemm_rounded(false, true, no, ni, n, dz16_.data(), no, x16_[size_t(l)].data(), ni,
                       dW.data(), no);
        } else {
          gemm(precision_, false, true, no, ni, n, dZ.data(), no, X.data(), ni, dW.data(), no);
        }
      } else {
        dW.noalias() = dZ * X.transpose();
      }
      if (l == 0 && dx == nullptr) break;  // the first layer's input is data: skip its gradient
      CMapM W(params + shape_.weight_offset(l), no, ni);
      S* target = l == 0 ? dx : scratch_[ping].data();
      MapM dX(target, ni, n);
      if constexpr (std::is_same_v<S, float>) {
        if (rounds(ni, n, no)) {
          if (!dz_rounded) round_to_bf16(dZ.data(), no, n, no, dz16_);
          round_to_bf16(W.data(), no, ni, no, w16_);
          gemm_rounded(true, false, ni, n, no, w16_.data(), no, dz16_.data(), no, dX.data(), ni);
        } else {
          gemm(precision_, true, false, ni, n, no, W.data(), no, dZ.data(), no, dX.data(), ni);
        }
      } else {
        dX.noalias() = W.transpose() * dZ;
      }
      if (l == 0) break;
      derivative_and_bias_grad(l - 1, target, n, true, grads + shape_.bias_offset(l - 1));
      dz = target;
      ping ^= 1;
    }
  }

 private:
  // A whole batch's activations up to this size are cache-resident anyway (a core's L2 on the
  // CPUs measured); beyond it evaluate() works in blocks of half of it.
  static constexpr size_t kEvalCacheBytes = size_t(1) << 20;

  // Layer l on n columns: y = f(W x + b).
  void layer(const S* params, int l, const S* in, S* y, int n) {
    const int ni = shape_.layer_in(l), no = shape_.layer_out(l);
    CMapM W(params + shape_.weight_offset(l), no, ni);
    CMapV b(params + shape_.bias_offset(l), no);
    CMapM X(in, ni, n);
    MapM Y(y, no, n);
    if constexpr (std::is_same_v<S, float>) {
      if (rounds(no, n, ni)) {
        // The rounded input is kept for backward()'s weight gradient of this layer.
        if (x16_.size() < size_t(shape_.layers())) x16_.resize(size_t(shape_.layers()));
        round_to_bf16(in, ni, n, ni, x16_[size_t(l)]);
        round_to_bf16(W.data(), no, ni, no, w16_);
        gemm_rounded(false, false, no, n, ni, w16_.data(), no, x16_[size_t(l)].data(), ni, Y.data(),
                     no);
      } else {
        gemm(precision_, false, false, no, n, ni, W.data(), no, X.data(), ni, Y.data(), no);
      }
    } else {
      Y.noalias() = W * X;
    }
    if (!shape_.layer_activated(l)) {
      Y.colwise() += b;
    } else if (shape_.act == Activation::tanh) {
      for (int j = 0; j < n; ++j) Y.col(j) = (Y.col(j) + b).array().tanh().matrix();
    } else {
      for (int j = 0; j < n; ++j) Y.col(j) = (Y.col(j) + b).cwiseMax(S(0));
    }
  }

  // d <- d * f'(y_l) in place (when `activated`), reading y_l from layer l's stored output, and
  // db = row sums of the result. Column by column, so every element's sum runs in sample order
  // whatever the buffers' alignment (a vectorised row-wise reduction would peel by address).
  void derivative_and_bias_grad(int l, S* d, int n, bool activated, S* bias_grad) {
    const int no = shape_.layer_out(l);
    MapM D(d, no, n);
    MapV db(bias_grad, no);
    db.setZero();
    const Mat& Y = acts_[l];
    for (int j = 0; j < n; ++j) {
      if (activated) {
        if (shape_.act == Activation::tanh) {
          D.col(j).array() *= (S(1) - Y.col(j).array().square());
        } else {
          D.col(j).array() *= (Y.col(j).array() > S(0)).template cast<S>();
        }
      }
      db += D.col(j);
    }
  }

  // bf16 products: whether this product shape is rounded (learners/gemm.h), the layers' rounded
  // inputs of the last forward pass, and scratch for a rounded weight matrix and dZ.
  bool rounds(int m, int n, int k) const {
    return precision_ == Precision::bf16 && bf16_shape(m, n, k);
  }
  std::vector<Bf16Buffer> x16_;
  Bf16Buffer w16_, dz16_;

  MlpShape shape_;
  Precision precision_ = Precision::fp32;
  int capacity_ = 0;
  std::vector<Mat> acts_;   // post-activation output of each layer
  Mat scratch_[2];          // ping-pong buffers for input gradients, sized by the first backward
  Mat eval_[2];             // evaluate()'s hidden activations of one block, ping-pong
  Mat eval_out_;            // evaluate()'s output, out x n
  bool evaluated_ = false;  // output() is evaluate()'s (copies stay self-contained: no pointers)
  int trained_cols_ = 0;    // columns of the last forward(), whose activations backward() reads
};

}  // namespace tp
