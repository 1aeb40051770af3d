// Single-threaded float matrix products for the networks: OpenBLAS when available, else Eigen.
#pragma once

#include <string>

namespace tp {

// C = op(A) * op(B) with column-major storage (C is m x n, op(A) m x k, op(B) k x n), never
// threaded internally: the learners' lanes already give each core a whole network.
void sgemm(bool trans_a, bool trans_b, int m, int n, int k, const float* a, int lda, const float* b,
           int ldb, float* c, int ldc);

// "auto" (default: OpenBLAS if libopenblas.so.0 loads, else Eigen), "openblas" or "eigen".
// Chosen once per process, before the first product; results differ between backends in the
// last bits, never between runs or thread counts of one backend.
void set_gemm_backend(const std::string& name);
// The backend in use, e.g. "openblas:SkylakeX" or "eigen".
std::string gemm_backend();

}  // namespace tp
