// Float GEMM dispatch: Debian's OpenBLAS loaded at run time (1 thread), Eigen as the fallback.
#include "learners/gemm.h"

#include <dlfcn.h>
#include <limits.h>

#include <Eigen/Core>

#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>

namespace tp {
namespace {

using SgemmFn = void (*)(const char*, const char*, const int*, const int*, const int*, const float*,
                         const float*, const int*, const float*, const int*, const float*, float*,
                         const int*);
using SetThreadsFn = void (*)(int);
using CoreNameFn = char* (*)();

struct Backend {
  std::string requested = "auto";
  std::string name = "eigen";
  SgemmFn sgemm = nullptr;
  std::once_flag once;
};

Backend& backend() {
  static Backend b;
  return b;
}

// The kernels follow the instruction set this build targets: an AVX-512 build asks OpenBLAS for
// its AVX-512 (SkylakeX) kernels, which OpenBLAS 0.3.21's own detection never picks on recent
// AMD CPUs, overriding an inherited OPENBLAS_CORETYPE (TP_OPENBLAS_CORETYPE chooses explicitly).
// OpenBLAS reads both variables when the library is loaded, which is why it is loaded here at
// run time and not linked.
void load_openblas(Backend& b) {
  if (const char* want = std::getenv("TP_OPENBLAS_CORETYPE")) {
    setenv("OPENBLAS_CORETYPE", want, 1);
  } else {
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
    setenv("OPENBLAS_CORETYPE", "SkylakeX", 1);
#endif
  }
  setenv("OPENBLAS_NUM_THREADS", "1", 1);
  // The OpenMP build of OpenBLAS is not meant to be entered from several threads of the
  // caller's at once (measured: the two lanes together ran 6x slower than one), so only the
  // pthread build (libopenblas0-pthread) is used, found beside the OpenMP one if need be.
  void* h = dlopen("libopenblas.so.0", RTLD_NOW | RTLD_LOCAL);
  if (!h) return;
  using ParallelFn = int (*)();
  auto parallel = reinterpret_cast<ParallelFn>(dlsym(h, "openblas_get_parallel"));
  if (parallel && parallel() == 2) {
    std::string path;
    Dl_info info{};
    if (void* sym = dlsym(h, "sgemm_"); sym && dladdr(sym, &info) && info.dli_fname) {
      char real[PATH_MAX];
      path = realpath(info.dli_fname, real) ? real : info.dli_fname;
    }
    dlclose(h);
    h = nullptr;
    const auto at = path.find("openblas-openmp");
    if (at == std::string::npos) return;
    path.replace(at, std::string("openblas-openmp").size(), "openblas-pthread");
    h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) return;
  }
  auto fn = reinterpret_cast<SgemmFn>(dlsym(h, "sgemm_"));
  if (!fn) return;
  if (auto st = reinterpret_cast<SetThreadsFn>(dlsym(h, "openblas_set_num_threads"))) st(1);
  b.sgemm = fn;
  b.name = "openblas";
  if (auto cn = reinterpret_cast<CoreNameFn>(dlsym(h, "openblas_get_corename")))
    b.name += std::string(":") + cn();
}

Backend& ready() {
  Backend& b = backend();
  std::call_once(b.once, [&b] {
    if (b.requested != "eigen") load_openblas(b);
    if (b.requested == "openblas" && !b.sgemm)
      throw std::runtime_error(
          "gemm backend 'openblas' requested but libopenblas.so.0 did not "
          "load (apt-get install libopenblas0-pthread)");
  });
  return b;
}

}  // namespace

void set_gemm_backend(const std::string& name) {
  if (name != "auto" && name != "openblas" && name != "eigen")
    throw std::invalid_argument("gemm backend '" + name + "' is not one of auto, openblas, eigen");
  backend().requested = name;
}

std::string gemm_backend() {
  return ready().name;
}

void sgemm(bool trans_a, bool trans_b, int m, int n, int k, const float* a, int lda, const float* b,
           int ldb, float* c, int ldc) {
  Backend& be = ready();
  if (m <= 0 || n <= 0) return;
  if (be.sgemm && k > 0) {
    const float one = 1.0f, zero = 0.0f;
    const char ta = trans_a ? 'T' : 'N', tb = trans_b ? 'T' : 'N';
    be.sgemm(&ta, &tb, &m, &n, &k, &one, a, &lda, b, &ldb, &zero, c, &ldc);
    return;
  }
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
  using Stride = Eigen::OuterStride<>;
  Eigen::Map<Mat, 0, Stride> C(c, m, n, Stride(ldc));
  Eigen::Map<const Mat, 0, Stride> A(a, trans_a ? k : m, trans_a ? m : k, Stride(lda));
  Eigen::Map<const Mat, 0, Stride> B(b, trans_b ? n : k, trans_b ? k : n, Stride(ldb));
  if (!trans_a && !trans_b)
    C.noalias() = A * B;
  else if (!trans_a && trans_b)
    C.noalias() = A * B.transpose();
  else if (trans_a && !trans_b)
    C.noalias() = A.transpose() * B;
  else
    C.noalias() = A.transpose() * B.transpose();
}

}  // namespace tp
