// bf16 against fp32 matrix products on this CPU: oneDNN's matmul in both precisions beside the
// learners' own sgemm (OpenBLAS), on the products of a PPO update (docs/benchmarks.md, "bf16").
//   bf16_gemm [--reps R] [--threads T]   (oneDNN's OpenMP threads; default 1, as sgemm)
// Prints one line per product shape: GFLOP/s of each and the bf16 product's largest relative
// error against fp32 (inputs rounded to bf16, fp32 accumulation).
#include <omp.h>
#include <oneapi/dnnl/dnnl.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/rng.h"
#include "learners/gemm.h"

namespace {

using Clock = std::chrono::steady_clock;

struct Shape {
  const char* what;
  int m, n, k;  // C (m x n) = A (m x k) * B (k x n)
};

// The products of one PPO minibatch step: forward W x X, the input gradient W^T dY and the
// weight gradient dY X^T, for the tank's (512, 512) trunk at minibatch 2048 and the arm's
// (256, 256, 256) at 256.
const Shape kShapes[] = {
    {"tank fwd 512x512, batch 2048", 512, 2048, 512},
    {"tank dW 512x512, batch 2048", 512, 512, 2048},
    {"tank fwd 512x136 (input layer)", 512, 2048, 136},
    {"arm fwd 256x256, batch 256", 256, 256, 256},
    {"arm dW 256x256, batch 256", 256, 256, 256},
};

template <class F>
double best_seconds(int reps, F&& f) {
  f();  // warm-up: first-touch, oneDNN's kernel generation
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

// Row-major matmul C = A * B in oneDNN, A/B of type `dt`, C fp32.
struct DnnlMatmul {
  dnnl::engine eng{dnnl::engine::kind::cpu, 0};
  dnnl::stream strm{eng};
  dnnl::matmul prim;
  dnnl::memory a, b, c;
  DnnlMatmul(const Shape& s, dnnl::memory::data_type dt) {
    using tag = dnnl::memory::format_tag;
    dnnl::memory::desc ad({s.m, s.k}, dt, tag::ab), bd({s.k, s.n}, dt, tag::ab),
        cd({s.m, s.n}, dnnl::memory::data_type::f32, tag::ab);
    prim = dnnl::matmul(dnnl::matmul::primitive_desc(dnnl::matmul::desc(ad, bd, cd), eng));
    a = dnnl::memory(ad, eng), b = dnnl::memory(bd, eng), c = dnnl::memory(cd, eng);
  }
  void run() {
    prim.execute(strm, {{DNNL_ARG_SRC, a}, {DNNL_ARG_WEIGHTS, b}, {DNNL_ARG_DST, c}});
    strm.wait();
  }
};

// fp32 -> bf16 by round-to-nearest-even (what oneDNN's reorder does).
uint16_t to_bf16(float x) {
  uint32_t u;
  std::memcpy(&u, &x, 4);
  u += 0x7FFF + ((u >> 16) & 1);
  return static_cast<uint16_t>(u >> 16);
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 20, threads = 1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) {
      reps = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: bf16_gemm [--reps R] [--threads T]\n");
      return 2;
    }
  }
  // oneDNN parallelises with OpenMP; the learners' sgemm is single-threaded by design.
  omp_set_num_threads(threads);
  std::printf("# oneDNN on %d thread(s), sgemm on 1 (%s); best of %d\n", threads,
              tp::gemm_backend().c_str(), reps);
  for (const Shape& s : kShapes) {
    const size_t na = size_t(s.m) * s.k, nb = size_t(s.k) * s.n, nc = size_t(s.m) * s.n;
    std::vector<float> A(na), B(nb), C(nc);
    tp::Rng rng(7);
    for (float& x : A) x = static_cast<float>(rng.normal());
    for (float& x : B) x = static_cast<float>(rng.normal());
    const double flop = 2.0 * s.m * s.n * s.k;
    // The learners' product: column-major, so C^T = B^T A^T in row-major terms.
    const double t_blas = best_seconds(reps, [&] {
      tp::sgemm(false, false, s.n, s.m, s.k, B.data(), s.n, A.data(), s.k, C.data(), s.n);
    });
    DnnlMatmul f32(s, dnnl::memory::data_type::f32), bf16(s, dnnl::memory::data_type::bf16);
    std::memcpy(f32.a.get_data_handle(), A.data(), na * 4);
    std::memcpy(f32.b.get_data_handle(), B.data(), nb * 4);
    auto* ab = static_cast<uint16_t*>(bf16.a.get_data_handle());
    auto* bb = static_cast<uint16_t*>(bf16.b.get_data_handle());
    for (size_t i = 0; i < na; ++i) ab[i] = to_bf16(A[i]);
    for (size_t i = 0; i < nb; ++i) bb[i] = to_bf16(B[i]);
    const double t_f32 = best_seconds(reps, [&] { f32.run(); });
    const double t_bf16 = best_seconds(reps, [&] { bf16.run(); });
    const float* c32 = static_cast<const float*>(f32.c.get_data_handle());
    const float* c16 = static_cast<const float*>(bf16.c.get_data_handle());
    // Relative to the row's scale: sqrt(k) for products of unit normals.
    double err = 0;
    for (size_t i = 0; i < nc; ++i) err = std::max(err, std::abs(double(c16[i]) - c32[i]));
    err /= std::sqrt(double(s.k));
    std::printf(
        "%-34s sgemm %7.1f  dnnl_f32 %7.1f  dnnl_bf16 %7.1f GFLOP/s  bf16/f32 %.2fx  "
        "bf16/sgemm %.2fx  max_err/sqrt(k) %.4f\n",
        s.what, flop / t_blas / 1e9, flop / t_f32 / 1e9, flop / t_bf16 / 1e9, t_f32 / t_bf16,
        t_blas / t_bf16, err);
  }
  return 0;
}
