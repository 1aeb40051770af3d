// precision=bf16's products (learners/gemm_bf16.cpp) against a hand-computed case and against
// fp32 within bounds derived from bfloat16's 8-bit significand; determinism across calls and
// threads; a network and a PPO update in bf16 beside fp32; refusal where the CPU cannot.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/rng.h"
#include "learners/gemm.h"
#include "learners/mlp.h"
#include "learners/sail_discriminator.h"

namespace tp {
namespace {

// bfloat16 keeps 8 significant bits: round-to-nearest has unit roundoff u = 2^-8.
constexpr double kU = 1.0 / 256.0;

float round_bf16(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  u += 0x7fffu + ((u >> 16) & 1u);
  u &= 0xffff0000u;
  float r;
  std::memcpy(&r, &u, 4);
  return r;
}

// Column-major op(A) (m x k) element (i, p).
float at(const std::vector<float>& a, bool trans, int i, int p, int ld) {
  return trans ? a[size_t(p) + size_t(i) * ld] : a[size_t(i) + size_t(p) * ld];
}

// The cosine of the angle between two gradients, summed in double.
double cosine(const std::vector<float>& a, const std::vector<float>& b) {
  double dot = 0, na = 0, nb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    dot += double(a[i]) * b[i];
    na += double(a[i]) * a[i];
    nb += double(b[i]) * b[i];
  }
  return dot / std::sqrt(na * nb);
}

#define SKIP_WITHOUT_BF16()                                 \
  if (!bf16_available())                                    \
  GTEST_SKIP() << "this CPU or build has no AVX-512 BF16; " \
                  "Bf16Products.RefusedWhereItCannotRun covers it"

TEST(Bf16Products, AHandComputedProductIsExact) {
  SKIP_WITHOUT_BF16();
  // 16 x 16 (the smallest shape rounded): entries that are multiples of 1/4 below 2 have at most
  // 8 significant bits, so they are bf16 already and every sum is exact in fp32.
  const int N = 16;
  std::vector<float> a(N * N), b(N * N), c(N * N, 99.0f);
  for (int i = 0; i < N; ++i)
    for (int p = 0; p < N; ++p) {
      a[size_t(i) + size_t(p) * N] = float((i + 2 * p) % 5 - 2) * 0.5f;
      b[size_t(i) + size_t(p) * N] = float((3 * i + p) % 7 - 3) * 0.25f;
    }
  gemm(Precision::bf16, false, false, N, N, N, a.data(), N, b.data(), N, c.data(), N);
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) {
      double want = 0;  // by hand: the sum over p of a(i, p) b(p, j)
      for (int p = 0; p < N; ++p)
        want += double(a[size_t(i) + size_t(p) * N]) * b[size_t(p) + size_t(j) * N];
      ASSERT_EQ(c[size_t(i) + size_t(j) * N], float(want)) << i << ", " << j;
    }
  // c(0, 0) by hand: a(0, p) = -1 0 1 -.5 .5 -1 0 1 -.5 .5 -1 0 1 -.5 .5 -1 and b(p, 0) =
  // -.75 0 .75 -.25 .5 -.5 .25 -.75 0 .75 -.25 .5 -.5 .25 -.75 0, whose products sum to 1.25.
  EXPECT_EQ(c[0], 1.25f);
}

TEST(Bf16Products, ProductsWithADimensionBelow16RunInFp32) {
  SKIP_WITHOUT_BF16();
  Rng rng = Rng::stream(4, 1, 2);
  for (const auto [m, n, k] :
       {std::tuple{3, 64, 512}, std::tuple{512, 1, 512}, std::tuple{64, 64, 3}}) {
    std::vector<float> a(size_t(m) * k), b(size_t(k) * n), c16(size_t(m) * n), c32(c16);
    for (float& x : a) x = float(rng.normal());
    for (float& x : b) x = float(rng.normal());
    EXPECT_FALSE(bf16_shape(m, n, k));
    gemm(Precision::bf16, false, false, m, n, k, a.data(), m, b.data(), k, c16.data(), m);
    gemm(Precision::fp32, false, false, m, n, k, a.data(), m, b.data(), k, c32.data(), m);
    EXPECT_EQ(c16, c32) << m << "x" << n << "x" << k;
  }
}

TEST(Bf16Products, WithinTheRoundingBoundOfFp32ForEveryTransposeAndOddShapes) {
  SKIP_WITHOUT_BF16();
  Rng rng = Rng::stream(5, 1, 2);
  struct Case {
    int m, n, k, pad;
  };
  for (const Case cs : {Case{37, 19, 53, 3}, Case{512, 64, 136, 0}, Case{16, 300, 17, 1}}) {
    for (int t = 0; t < 4; ++t) {
      const bool ta = t & 1, tb = t & 2;
      const int lda = (ta ? cs.k : cs.m) + cs.pad, ldb = (tb ? cs.n : cs.k) + cs.pad,
                ldc = cs.m + cs.pad;
      std::vector<float> a(size_t(lda) * (ta ? cs.m : cs.k)), b(size_t(ldb) * (tb ? cs.k : cs.n));
      for (float& x : a) x = float(rng.normal());
      for (float& x : b) x = float(rng.normal() * 3.0);
      std::vector<float> c16(size_t(ldc) * cs.n, 0.0f), c32(c16);
      gemm(Precision::bf16, ta, tb, cs.m, cs.n, cs.k, a.data(), lda, b.data(), ldb, c16.data(),
           ldc);
      gemm(Precision::fp32, ta, tb, cs.m, cs.n, cs.k, a.data(), lda, b.data(), ldb, c32.data(),
           ldc);
      double worst_rounded = 0, worst_fp32 = 0;
      for (int i = 0; i < cs.m; ++i)
        for (int j = 0; j < cs.n; ++j) {
          double rounded = 0, mag = 0;
          for (int p = 0; p < cs.k; ++p) {
            const float x = at(a, ta, i, p, lda), y = at(b, tb, p, j, ldb);
            rounded += double(round_bf16(x)) * round_bf16(y);
            mag += std::fabs(double(x) * y);
          }
          const double got = c16[size_t(i) + size_t(j) * ldc];
          // Against the exact product of the rounded inputs: fp32 accumulation only.
          const double acc = cs.k * 0x1p-24 * 1.01 * mag;
          worst_rounded = std::max(worst_rounded, std::fabs(got - rounded) / acc);
          // Against fp32 of the unrounded inputs: each factor off by at most u, so each term by
          // (2u + u^2), plus both accumulations.
          const double bound = (2 * kU + kU * kU) * mag + 2 * acc;
          worst_fp32 =
              std::max(worst_fp32, std::fabs(got - c32[size_t(i) + size_t(j) * ldc]) / bound);
        }
      EXPECT_LE(worst_rounded, 1.0)
          << cs.m << "x" << cs.n << "x" << cs.k << " ta " << ta << " tb " << tb;
      EXPECT_LE(worst_fp32, 1.0) << cs.m << "x" << cs.n << "x" << cs.k << " ta " << ta << " tb "
                                 << tb;
      // Padding rows of C are never written.
      for (int j = 0; j < cs.n; ++j)
        for (int i = cs.m; i < ldc; ++i) EXPECT_EQ(c16[size_t(i) + size_t(j) * ldc], 0.0f);
    }
  }
}

TEST(Bf16Products, TheSameOnEveryCallAndOnEveryThread) {
  SKIP_WITHOUT_BF16();
  Rng rng = Rng::stream(9, 1, 2);
  const int m = 256, n = 512, k = 256;
  std::vector<float> a(size_t(m) * k), b(size_t(k) * n);
  for (float& x : a) x = float(rng.normal());
  for (float& x : b) x = float(rng.normal());
  auto product = [&] {
    std::vector<float> c(size_t(m) * n);
    gemm(Precision::bf16, false, true, m, n, k, a.data(), m, b.data(), n, c.data(), m);
    return c;
  };
  const std::vector<float> first = product();
  EXPECT_EQ(product(), first);
  std::vector<float> t1, t2;
  std::thread x([&] { t1 = product(); }), y([&] { t2 = product(); });
  x.join();
  y.join();
  EXPECT_EQ(t1, first);
  EXPECT_EQ(t2, first);
}

TEST(Bf16Products, ANetworksForwardAndGradientsFollowFp32) {
  SKIP_WITHOUT_BF16();
  const MlpShape shape{20, {64, 64}, 3, Activation::tanh, false};
  Mlp<float> n32(shape), n16(shape, Precision::bf16);
  EXPECT_EQ(n16.precision(), Precision::bf16);
  Rng rng = Rng::stream(3, 1, 2);
  std::vector<float> params(shape.param_count()), x(20 * 128), dout(3 * 128);
  for (float& p : params) p = float(rng.normal() * 0.2);
  for (float& v : x) v = float(rng.normal());
  for (float& v : dout) v = float(rng.normal());
  n32.forward(params.data(), x.data(), 128);
  n16.forward(params.data(), x.data(), 128);
  double diff = 0, scale = 0;
  for (int j = 0; j < 3 * 128; ++j) {
    diff = std::max(diff, double(std::fabs(n32.output()[j] - n16.output()[j])));
    scale = std::max(scale, double(std::fabs(n32.output()[j])));
  }
  EXPECT_GT(diff, 0.0) << "bf16 products cannot be bit-equal to fp32 here";
  EXPECT_LT(diff, 0.05 * scale);
  std::vector<float> g32(params.size()), g16(params.size()), d32 = dout, d16 = dout;
  n32.backward(params.data(), g32.data(), x.data(), 128, d32.data(), nullptr);
  n16.backward(params.data(), g16.data(), x.data(), 128, d16.data(), nullptr);
  EXPECT_GT(cosine(g32, g16), 0.999) << "the gradients point the same way";
}

// SAIL's discriminator: its loss, the gradient penalty's double backpropagation included, in bf16
// beside fp32 on the same parameters and batch (the same bounds as a network's).
TEST(Bf16Products, SailsDiscriminatorFollowsFp32ThroughItsGradientPenalty) {
  SKIP_WITHOUT_BF16();
  const int in = 31, M = 64;
  SailDiscriminator<float> d32(in, {64, 64}), d16(in, {64, 64}, Precision::bf16);
  EXPECT_EQ(d16.precision(), Precision::bf16);
  d32.init(7);
  d16.params() = d32.params();
  Rng rng = Rng::stream(5, 1, 2);
  std::vector<float> x(size_t(in) * 2 * M), inter(size_t(in) * M);
  for (float& v : x) v = float(rng.normal());
  for (float& v : inter) v = float(rng.normal());
  const SailDiscLoss l32 = d32.loss_and_grad(x.data(), M, inter.data(), 0.01, 10.0);
  const SailDiscLoss l16 = d16.loss_and_grad(x.data(), M, inter.data(), 0.01, 10.0);
  EXPECT_NE(l32.total, l16.total) << "bf16 products cannot be bit-equal to fp32 here";
  EXPECT_NEAR(l16.total, l32.total, 0.05 * std::fabs(l32.total));
  EXPECT_NEAR(l16.penalty, l32.penalty, 0.05 * l32.penalty);
  EXPECT_GT(l32.penalty, 0.0);
  const std::vector<float>&g32 = d32.grads(), &g16 = d16.grads();
  EXPECT_GT(cosine(g32, g16), 0.999) << "the gradients point the same way";
  // The same bits on a second call.
  const std::vector<float> first = g16;
  d16.loss_and_grad(x.data(), M, inter.data(), 0.01, 10.0);
  EXPECT_EQ(d16.grads(), first);
}

TEST(Bf16Products, RefusedWhereItCannotRun) {
  EXPECT_NO_THROW(check_precision(Precision::fp32));
  if (bf16_available()) {
    EXPECT_NO_THROW(check_precision(Precision::bf16));
    return;
  }
  try {
    Mlp<float> net(MlpShape{4, {8}, 1, Activation::tanh, false}, Precision::bf16);
    ADD_FAILURE() << "a bf16 network was built where bf16 cannot run";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_TRUE(what.find("avx512_bf16") != std::string::npos ||
                what.find("oneDNN") != std::string::npos)
        << what;
  }
}

}  // namespace
}  // namespace tp
