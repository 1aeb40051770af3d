// bfloat16 products through oneDNN's matmul: inputs rounded to bf16, fp32 accumulation and result.
#include <stdexcept>
#include <string>

#include "learners/gemm.h"

#ifdef TP_HAVE_DNNL
#include <immintrin.h>
#include <omp.h>

#include <oneapi/dnnl/dnnl.hpp>

#include <cstdint>
#include <cstring>
#include <map>
#include <tuple>
#include <vector>
#endif

namespace tp {

#ifdef TP_HAVE_DNNL
namespace {

using dt = dnnl::memory::data_type;

bool cpu_has_bf16() {
  static const bool has = __builtin_cpu_supports("avx512bf16") != 0;
  return has;
}

// Round to nearest even (NaN stays NaN): the rounding oneDNN's and the CPU's conversions use.
inline uint16_t to_bf16(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<uint16_t>((u >> 16) | 0x40);
  u += 0x7fffu + ((u >> 16) & 1u);
  return static_cast<uint16_t>(u >> 16);
}

// n floats rounded with the CPU's own conversion (VCVTNEPS2BF16: nearest even, the same result
// as to_bf16 for every input but NaN payloads), 16 at a time, the tail by to_bf16.
__attribute__((target("avx512f,avx512bf16"))) void round_run(const float* x, int n, uint16_t* o) {
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m256bh h = _mm512_cvtneps_pbh(_mm512_loadu_ps(x + i));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(o + i), reinterpret_cast<const __m256i&>(h));
  }
  for (; i < n; ++i) o[i] = to_bf16(x[i]);
}

// One product shape's primitive and its memory descriptors, made once per thread and shape
// (making one costs far more than running it).
struct Product {
  dnnl::matmul prim;
  dnnl::memory::desc src, wei, dst;
};

struct ThreadState {
  dnnl::engine eng{dnnl::engine::kind::cpu, 0};
  dnnl::stream strm{eng};
  std::map<std::tuple<bool, bool, int, int, int, int, int, int>, Product> products;
  Bf16Buffer a16, b16;
};

}  // namespace

void round_to_bf16(const float* x, int rows, int cols, int ld, Bf16Buffer& out) {
  if (rows <= 0 || cols <= 0) return;
  out.resize(size_t(ld) * size_t(cols - 1) + size_t(rows));
  if (!cpu_has_bf16()) {  // the same values without the instruction
    for (int j = 0; j < cols; ++j)
      for (int i = 0; i < rows; ++i) out[size_t(j) * ld + i] = to_bf16(x[size_t(j) * ld + i]);
    return;
  }
  if (ld == rows) {  // contiguous: one run
    round_run(x, rows * cols, out.data());
    return;
  }
  for (int j = 0; j < cols; ++j) round_run(x + size_t(j) * ld, rows, out.data() + size_t(j) * ld);
}

namespace {

ThreadState& thread_state() {
  thread_local ThreadState s = [] {
    omp_set_num_threads(1);  // one oneDNN thread per caller: the learners' lanes own the cores
    return ThreadState{};
  }();
  return s;
}

}  // namespace

bool bf16_available() {
  return cpu_has_bf16();
}

void check_precision(Precision p) {
  if (p == Precision::bf16 && !cpu_has_bf16())
    throw std::runtime_error(
        "precision=bf16 needs a CPU with AVX-512 BF16 (lscpu flag avx512_bf16); this one has "
        "none, and emulating it would be slower than fp32: use precision=fp32");
}

// Column-major C (m x n) = op(A) op(B) is row-major C^T (n x m) = op(B)^T (n x k) op(A)^T (k x m):
// oneDNN's src is op(B)^T, its weights op(A)^T, its dst C^T with row stride ldc.
void gemm_rounded(bool ta, bool tb, int m, int n, int k, const uint16_t* a, int lda,
                  const uint16_t* b, int ldb, float* c, int ldc) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  ThreadState& s = thread_state();
  const auto key = std::make_tuple(ta, tb, m, n, k, lda, ldb, ldc);
  auto it = s.products.find(key);
  if (it == s.products.end()) {
    using dims = dnnl::memory::dims;
    // op(B)^T (j, p): B(p, j) = b[p + j ldb] without transpose, b[j + p ldb] with.
    const dnnl::memory::desc src({n, k}, dt::bf16, tb ? dims{1, ldb} : dims{ldb, 1});
    // op(A)^T (p, i): A(i, p) = a[i + p lda] without transpose, a[p + i lda] with.
    const dnnl::memory::desc wei({k, m}, dt::bf16, ta ? dims{1, lda} : dims{lda, 1});
    const dnnl::memory::desc dst({n, m}, dt::f32, dims{ldc, 1});
    const dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(src, wei, dst), s.eng);
    it = s.products.emplace(key, Product{dnnl::matmul(pd), src, wei, dst}).first;
  }
  Product& p = it->second;
  // oneDNN reads the inputs only; its memory objects take non-const pointers.
  dnnl::memory sm(p.src, s.eng, const_cast<uint16_t*>(b)),
      wm(p.wei, s.eng, const_cast<uint16_t*>(a)), dm(p.dst, s.eng, c);
  p.prim.execute(s.strm, {{DNNL_ARG_SRC, sm}, {DNNL_ARG_WEIGHTS, wm}, {DNNL_ARG_DST, dm}});
  s.strm.wait();
}

namespace {

void bf16_gemm(bool ta, bool tb, int m, int n, int k, const float* a, int lda, const float* b,
               int ldb, float* c, int ldc) {
  ThreadState& s = thread_state();
  // op(A) is m x k: stored as A (m x k, ld lda) or, transposed, as k x m.
  round_to_bf16(a, ta ? k : m, ta ? m : k, lda, s.a16);
  round_to_bf16(b, tb ? n : k, tb ? k : n, ldb, s.b16);
  gemm_rounded(ta, tb, m, n, k, s.a16.data(), lda, s.b16.data(), ldb, c, ldc);
}

}  // namespace

#else  // built without oneDNN

bool bf16_available() {
  return false;
}

void check_precision(Precision p) {
  if (p == Precision::bf16)
    throw std::runtime_error(
        "precision=bf16 needs oneDNN: this build has none (apt-get install libdnnl-dev, then "
        "rebuild)");
}

void round_to_bf16(const float*, int, int, int, Bf16Buffer&) {
  check_precision(Precision::bf16);
}

void gemm_rounded(bool, bool, int, int, int, const uint16_t*, int, const uint16_t*, int, float*,
                  int) {
  check_precision(Precision::bf16);
}

namespace {
void bf16_gemm(bool, bool, int, int, int, const float*, int, const float*, int, float*, int) {
  check_precision(Precision::bf16);
}
}  // namespace

#endif

void gemm(Precision p, bool trans_a, bool trans_b, int m, int n, int k, const float* a, int lda,
          const float* b, int ldb, float* c, int ldc) {
  if (p == Precision::fp32 || !bf16_shape(m, n, k)) {
    sgemm(trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc);
    return;
  }
  bf16_gemm(trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc);
}

}  // namespace tp
