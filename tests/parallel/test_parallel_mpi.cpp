// Data-parallel PPO on 2 MPI ranks against one process on the concatenated batch (ctest -L mpi).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "../learners/ppo_on_tiny_task.h"
#include "core/rng.h"
#include "learners/normalizer.h"
#include "learners/ppo.h"
#include "parallel/communicator.h"
#include "parallel_test_util.h"

namespace tp {
namespace {

using testing::PpoOnTinyTask;
using testing::TinyKind;

std::shared_ptr<Communicator> world;

// True when every rank holds the same bits in v (compared through an allgather).
bool same_on_every_rank(const std::vector<float>& v) {
  std::vector<double> mine(v.begin(), v.end()), all(mine.size() * world->size());
  world->allgather(mine, all);
  for (int k = 1; k < world->size(); ++k)
    if (std::memcmp(&all[0], &all[size_t(k) * mine.size()], sizeof(double) * mine.size()) != 0)
      return false;
  return true;
}

// Measured tolerances (Release, x86-64, this test's sizes): the averaged gradient differs from
// the concatenated minibatch's by 1.9e-7 of its largest component, the parameters after three
// Adam steps by 8e-8 (relative to the largest parameter), from the GEMMs summing the rows in
// another order. Breaking the data-parallel parts gives: no gradient average 1e-1 and 7e-3,
// per-rank advantage normalisation and Z 9e-3 and 7e-6.
constexpr double kGradTol = 1e-5, kParamTol = 1e-6, kStatTol = 1e-10;

TEST(ParallelMpi, TwoRanksEqualOneProcessOnTheConcatenatedBatch) {
  ASSERT_EQ(world->size(), 2);
  const int N = 32, T = 16, half = N / 2, B = T * N;
  for (const char* topo : {"shared", "separate"}) {
    // Every rank builds the whole batch and the single-process reference; it then trains its own
    // learner on its half of the instances. One minibatch per epoch: the epochs' shuffles do not
    // change which rows a step sees.
    PpoOnTinyTask full(TinyKind::reach, N, testing::parallel_ppo_config(topo, B, 3), 1, 0.5, 21);
    full.collector->collect(*full.env, full.ppo->policy(), full.mixer.get(), T, full.ro);
    ASSERT_GT(full.ro.demo_share(), 0.2);
    const Rollout mine = testing::slice_instances(full.ro, world->rank() * half, half);
    const Config c = testing::parallel_ppo_config(topo, B / 2, 3);
    const PpoDef def = read_ppo_def(c, full.env->obs_dim(), full.env->act_dim());
    Ppo rank(def, half, &full.env->pool());
    rank.set_communicator(world.get());
    ASSERT_EQ(rank.policy().params(), full.ppo->policy().params());

    const PpoStats sf = full.ppo->update(full.ro), sr = rank.update(mine);
    const double dg = testing::relative_max_diff(rank.policy().grads(), full.ppo->policy().grads());
    const double dp =
        testing::relative_max_diff(rank.policy().params(), full.ppo->policy().params());
    std::printf("[%s rank %d] gradient rel diff %.3g, parameters rel diff %.3g\n", topo,
                world->rank(), dg, dp);
    EXPECT_LT(dg, kGradTol) << topo;
    EXPECT_LT(dp, kParamTol) << topo;
    EXPECT_TRUE(same_on_every_rank(rank.policy().params())) << topo;
    EXPECT_NEAR(sr.total_loss, sf.total_loss, 1e-4 * (1 + std::abs(sf.total_loss))) << topo;
    EXPECT_NEAR(sr.explained_variance, sf.explained_variance, 1e-6) << topo;
    EXPECT_NEAR(sr.demo_share, sf.demo_share, 1e-12) << topo;
    // The normalisers' statistics: the whole batch's, on every rank.
    const RunningMeanStd &of = full.ppo->policy().obs_normalizer().stats(),
                         &orank = rank.policy().obs_normalizer().stats();
    EXPECT_EQ(orank.count(), of.count());
    for (int j = 0; j < of.dim(); ++j) {
      EXPECT_NEAR(orank.mean()[j], of.mean()[j], kStatTol * (1 + std::abs(of.mean()[j])));
      EXPECT_NEAR(orank.var()[j], of.var()[j], kStatTol * of.var()[j]);
    }
    const RunningMeanStd &rf = full.ppo->reward_normalizer().stats(),
                         &rr = rank.reward_normalizer().stats();
    EXPECT_EQ(rr.count(), rf.count());
    EXPECT_NEAR(rr.var()[0], rf.var()[0], kStatTol * rf.var()[0]);
    EXPECT_NEAR(rr.mean()[0], rf.mean()[0], kStatTol * (1 + std::abs(rf.mean()[0])));
  }
}

// Rank statistics merged through the communicator equal those of the concatenated data: each
// step's batch is rank 0's rows then rank 1's.
TEST(ParallelMpi, NormaliserStatisticsMergeAsTheConcatenatedData) {
  const int K = world->size(), T = 6, N = 5, d = 4;
  std::vector<std::vector<float>> obs(K);
  std::vector<std::vector<float>> rew(K);
  Rng rng(9);
  for (int k = 0; k < K; ++k) {
    obs[k].resize(size_t(T) * N * d);
    for (float& x : obs[k]) x = float(rng.normal() * (k + 1) + 3 * k);
    rew[k].resize(size_t(T) * N);
    for (float& x : rew[k]) x = float(rng.normal() + k);
  }
  std::vector<float> obs_all, rew_all;
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < K; ++k) {
      obs_all.insert(obs_all.end(), obs[k].begin() + size_t(t) * N * d,
                     obs[k].begin() + size_t(t + 1) * N * d);
      rew_all.insert(rew_all.end(), rew[k].begin() + size_t(t) * N,
                     rew[k].begin() + size_t(t + 1) * N);
    }
  const int me = world->rank();
  ObsNormalizer whole(d, true), part(d, true);
  whole.update(obs_all.data(), T * N * K, N * K);
  part.update(obs[me].data(), T * N, N, world.get());
  EXPECT_EQ(part.stats().count(), whole.stats().count());
  for (int j = 0; j < d; ++j) {
    EXPECT_NEAR(part.stats().mean()[j], whole.stats().mean()[j],
                1e-12 * (1 + std::abs(whole.stats().mean()[j])));
    EXPECT_NEAR(part.stats().var()[j], whole.stats().var()[j], 1e-12 * whole.stats().var()[j]);
  }
  // Episode ends at different steps on each instance, so the per-instance returns reset.
  std::vector<uint8_t> term_all(size_t(T) * N * K, 0), trunc_all(term_all.size(), 0);
  for (size_t i = 0; i < term_all.size(); i += 7) term_all[i] = 1;
  std::vector<uint8_t> term(size_t(T) * N), trunc(term.size(), 0);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) term[size_t(t) * N + i] = term_all[size_t(t) * N * K + me * N + i];
  RewardNormalizer rw(N * K, 0.99, true), rp(N, 0.99, true);
  std::vector<float> out_all(rew_all.size()), out(size_t(T) * N);
  rw.apply(T, N * K, rew_all.data(), term_all.data(), trunc_all.data(), out_all.data());
  rp.apply(T, N, rew[me].data(), term.data(), trunc.data(), out.data(), world.get());
  EXPECT_EQ(rp.stats().count(), rw.stats().count());
  EXPECT_NEAR(rp.var(), rw.var(), 1e-12 * rw.var());
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i)
      EXPECT_NEAR(out[size_t(t) * N + i], out_all[size_t(t) * N * K + me * N + i], 1e-6);
}

// Each rank collects with its own seed stream; two trainings of the same seed and rank count give
// the same bits, and every rank holds the same parameters throughout.
TEST(ParallelMpi, SameSeedSameBitsAndIdenticalRanks) {
  std::vector<float> params[2];
  std::vector<uint8_t> saved[2];
  for (int run = 0; run < 2; ++run) {
    const Config c = testing::parallel_ppo_config("shared", 64, 2);
    PpoOnTinyTask s(TinyKind::reach, 16, c, 1, 0.5, derive_seed(31, world->rank()));
    s.ppo->set_communicator(world.get());
    for (int it = 0; it < 3; ++it) {
      s.collector->collect(*s.env, s.ppo->policy(), s.mixer.get(), 16, s.ro);
      s.ppo->update(s.ro);
      EXPECT_TRUE(same_on_every_rank(s.ppo->policy().params())) << "iteration " << it;
    }
    params[run] = s.ppo->policy().params();
    saved[run] = s.ppo->save();
  }
  EXPECT_EQ(params[0], params[1]);
  EXPECT_EQ(saved[0], saved[1]);
}

TEST(ParallelMpi, RndIsRefusedOnMoreThanOneRank) {
  Config c = testing::parallel_ppo_config("shared", 64, 1);
  c.set("rnd", true);
  PpoOnTinyTask s(TinyKind::reach, 4, c, 1, 1.0, 3);
  try {
    s.ppo->set_communicator(world.get());
    FAIL() << "RND was accepted on " << world->size() << " ranks";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'rnd'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tp

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  tp::world = tp::mpi_world();
  if (tp::world->size() != 2) {
    std::fprintf(stderr, "test_parallel_mpi: run it under mpirun -np 2 (it has %d ranks)\n",
                 tp::world->size());
    return 2;
  }
  int rc = RUN_ALL_TESTS();
  // The job fails when any rank failed.
  double failed = rc != 0;
  tp::world->allreduce_sum(std::span<double>(&failed, 1));
  tp::world.reset();
  return failed > 0 ? 1 : 0;
}
