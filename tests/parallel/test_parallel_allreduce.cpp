// The MPI sums on any rank count (ctest -L mpi runs it on 2 and 3 ranks): the reduce-scatter
// form gives every rank the bits of the rank-order sum in double, as the gathering form does.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <span>
#include <vector>

#include "core/rng.h"
#include "parallel/communicator.h"

namespace tp {
namespace {

std::shared_ptr<Communicator> world;

// Rank r's values: a stream of its own, spread over magnitudes so rounding order would show.
template <class T>
std::vector<T> values_of(int rank, size_t n) {
  Rng rng = Rng::stream(77, uint64_t(rank), n);
  std::vector<T> v(n);
  for (T& x : v) x = T(rng.normal() * std::pow(10.0, rng.uniform(-6, 6)));
  return v;
}

template <class T>
void expect_rank_order_sums(size_t n) {
  const int K = world->size();
  std::vector<T> v = values_of<T>(world->rank(), n);
  world->allreduce_sum(std::span<T>(v));
  // The reference: every rank's values, recomputed here, summed in rank order in double.
  std::vector<std::vector<T>> all;
  for (int k = 0; k < K; ++k) all.push_back(values_of<T>(k, n));
  size_t differ = 0;
  for (size_t i = 0; i < n; ++i) {
    double s = 0;
    for (int k = 0; k < K; ++k) s += double(all[size_t(k)][i]);
    const T want = static_cast<T>(s);
    differ += std::memcmp(&want, &v[i], sizeof(T)) != 0;
  }
  EXPECT_EQ(differ, 0u) << n << " elements on " << K << " ranks";
  // Every rank holds the same bits.
  std::vector<double> mine(v.begin(), v.end()), gathered(mine.size() * size_t(K));
  world->allgather(mine, gathered);
  for (int k = 1; k < K; ++k)
    EXPECT_EQ(std::memcmp(gathered.data(), gathered.data() + size_t(k) * n, sizeof(double) * n), 0);
}

TEST(MpiSums, RankOrderBitsForSmallAndLargeBuffersOfBothTypes) {
  // Below 4096 elements the gathering form runs; from it the reduce-scatter, with chunks that do
  // not divide evenly (4097, 100003) and a rank count that does not divide the buffer.
  for (size_t n :
       {size_t(1), size_t(5), size_t(4095), size_t(4096), size_t(4097), size_t(100003)}) {
    expect_rank_order_sums<float>(n);
    expect_rank_order_sums<double>(n);
  }
}

}  // namespace
}  // namespace tp

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  tp::world = tp::mpi_world();
  int rc = RUN_ALL_TESTS();
  double failed = rc != 0;
  tp::world->allreduce_sum(std::span<double>(&failed, 1));
  tp::world.reset();
  return failed > 0 ? 1 : 0;
}
