// Single-threaded float matrix products for the networks: OpenBLAS when available, else Eigen;
// and the same products with bfloat16 inputs through oneDNN (AVX-512 BF16).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace tp {

// How a network's products run. fp32: sgemm below. bf16: both inputs rounded to bfloat16
// (nearest even, 8-bit mantissa), products accumulated in fp32, the result fp32; everything
// around the products (activations, gradients' sums, Adam, reductions) stays fp32.
enum class Precision { fp32, bf16 };

inline std::span<const char* const> field_names(Precision) {  // core/fields.h
  static constexpr const char* names[] = {"fp32", "bf16"};
  return names;
}

// C = op(A) * op(B) with column-major storage (C is m x n, op(A) m x k, op(B) k x n), never
// threaded internally: the learners' lanes already give each core a whole network.
void sgemm(bool trans_a, bool trans_b, int m, int n, int k, const float* a, int lda, const float* b,
           int ldb, float* c, int ldc);

// C = op(A) * op(B) as sgemm, in precision p. bf16 is deterministic for one build and CPU (one
// oneDNN thread per call, kernels chosen by shape), never bit-equal to fp32.
void gemm(Precision p, bool trans_a, bool trans_b, int m, int n, int k, const float* a, int lda,
          const float* b, int ldb, float* c, int ldc);

// Whether gemm(bf16, ...) rounds this shape: a product with a dimension below 16 (a single
// instance's forward pass, a network's 1- to 4-wide output layer) runs in fp32, where rounding the
// operands would cost more than the product saves.
inline bool bf16_shape(int m, int n, int k) {
  return m >= 16 && n >= 16 && k >= 16;
}

// Building blocks of the bf16 path for a caller that rounds an operand once and uses it in
// several products (a network's layer input in the forward pass and in its weight gradient).
// round_to_bf16: a column-major rows x cols block of leading dimension ld into `out`, rounded to
// nearest even, with the same leading dimension. gemm_rounded: gemm on operands so rounded.
using Bf16Buffer = std::vector<uint16_t>;
void round_to_bf16(const float* x, int rows, int cols, int ld, Bf16Buffer& out);
void gemm_rounded(bool trans_a, bool trans_b, int m, int n, int k, const uint16_t* a, int lda,
                  const uint16_t* b, int ldb, float* c, int ldc);

// Throws std::runtime_error saying why when precision p cannot run here: bf16 needs a build with
// oneDNN (libdnnl-dev) and a CPU with AVX-512 BF16 (lscpu flag avx512_bf16). A learner checks
// at construction, so a run refuses at its start and never falls back to a slow emulation.
void check_precision(Precision p);
// Whether bf16 products can run here (check_precision would not throw).
bool bf16_available();

// "auto" (default: OpenBLAS if libopenblas.so.0 loads, else Eigen), "openblas" or "eigen".
// Chosen once per process, before the first product; results differ between backends in the
// last bits, never between runs or thread counts of one backend.
void set_gemm_backend(const std::string& name);
// The backend in use, e.g. "openblas:SkylakeX" or "eigen".
std::string gemm_backend();

}  // namespace tp
