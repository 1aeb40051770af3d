// Data-parallel PPO on ranks that are threads of one process (no MPI needed): 2 and 4 ranks with
// a share of the batch each against one process on the whole batch.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../learners/ppo_on_tiny_task.h"
#include "../learners/tiny_tasks.h"
#include "learners/agent.h"
#include "learners/ppo.h"
#include "parallel/rank_seed.h"
#include "parallel_test_util.h"
#include "thread_ranks.h"

namespace tp {
namespace {

using testing::PpoOnTinyTask;
using testing::TinyKind;

// Tolerances as in test_parallel_mpi.cpp (measured there: 1.9e-7 and 8e-8 on 2 ranks).
constexpr double kGradTol = 1e-5, kParamTol = 1e-6;

TEST(ParallelThreads, RanksEqualOneProcessOnTheConcatenatedBatch) {
  const int N = 32, T = 16, B = T * N;
  for (int K : {2, 4})
    for (const char* topo : {"shared", "separate"}) {
      PpoOnTinyTask full(TinyKind::reach, N, testing::parallel_ppo_config(topo, B, 3), 1, 0.5, 21);
      full.collector->collect(*full.env, full.ppo->policy(), full.mixer.get(), T, full.ro);
      ASSERT_GT(full.ro.demo_share(), 0.2);
      const PpoDef def = read_ppo_def(testing::parallel_ppo_config(topo, B / K, 3),
                                      full.env->obs_dim(), full.env->act_dim());
      std::vector<Rollout> parts;
      for (int k = 0; k < K; ++k)
        parts.push_back(testing::slice_instances(full.ro, k * N / K, N / K));
      std::vector<std::vector<float>> grads(K), params(K);
      std::vector<double> losses(K);
      testing::ThreadRanks ranks(K);
      ranks.run([&](int k, Communicator& comm) {
        Ppo p(def, N / K, nullptr);
        p.set_communicator(&comm);
        losses[k] = p.update(parts[k]).total_loss;
        grads[k] = p.policy().grads();
        params[k] = p.policy().params();
      });
      const PpoStats sf = full.ppo->update(full.ro);
      for (int k = 0; k < K; ++k) {
        EXPECT_EQ(params[k], params[0]) << "rank " << k << " of " << K << " " << topo;
        EXPECT_EQ(losses[k], losses[0]);
      }
      const double dg = testing::relative_max_diff(grads[0], full.ppo->policy().grads());
      const double dp = testing::relative_max_diff(params[0], full.ppo->policy().params());
      std::printf("[K=%d %s] gradient rel diff %.3g, parameters rel diff %.3g\n", K, topo, dg, dp);
      EXPECT_LT(dg, kGradTol) << K << " " << topo;
      EXPECT_LT(dp, kParamTol) << K << " " << topo;
      EXPECT_NEAR(losses[0], sf.total_loss, 1e-4 * (1 + std::abs(sf.total_loss)));
    }
}

TEST(ParallelThreads, BytesOfEveryRankInRankOrder) {
  testing::ThreadRanks ranks(3);
  std::vector<std::vector<std::vector<uint8_t>>> got(3);
  ranks.run([&](int k, Communicator& comm) {
    const std::vector<uint8_t> mine(size_t(k) * 2 + 1, uint8_t(10 + k));  // lengths 1, 3, 5
    got[k] = comm.allgather_bytes(mine);
    std::vector<uint8_t> b;
    if (k == 0) b = {1, 2, 3, 4, 5, 6, 7};
    broadcast_bytes(comm, b);
    EXPECT_EQ(b, (std::vector<uint8_t>{1, 2, 3, 4, 5, 6, 7})) << "rank " << k;
  });
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(got[k].size(), 3u);
    for (int r = 0; r < 3; ++r)
      EXPECT_EQ(got[k][r], std::vector<uint8_t>(size_t(r) * 2 + 1, uint8_t(10 + r)));
  }
}

TEST(ParallelThreads, RankSeedKeepsRankZeroAndFitsEveryOptionReader) {
  EXPECT_EQ(rank_seed(7, 0), 7u);
  EXPECT_NE(rank_seed(7, 1), rank_seed(7, 2));
  EXPECT_NE(rank_seed(7, 1), rank_seed(8, 1));
  for (int r = 1; r < 64; ++r) EXPECT_LT(rank_seed(123, r), uint64_t(1) << 53);
}

// What `mpirun -np K taskphase run` does with agents, on 2 thread ranks: a warm start on rank 0
// alone, share_learner(), then iterations on each rank's own instances. The learners stay
// identical while the ranks' rollouts differ (their own streams); rank 0 with the single-process
// communicator is the agent without one.
TEST(ParallelThreads, AgentRanksKeepOneLearnerWithTheirOwnStreams) {
  const int N = 8, T = 16;
  const PpoDef def = [] {
    VecEnv probe(std::make_unique<testing::TinyTask>(TinyKind::reach, 1), 1, 1);
    return read_ppo_def(testing::parallel_ppo_config("separate", T * N / 2, 2), probe.obs_dim(),
                        probe.act_dim());
  }();
  IterateDef it;
  it.steps = T * N;
  it.mixer.beta = 0.5;
  BcWarmStartDef bc;
  bc.steps = 4 * N;

  std::vector<std::vector<float>> params(2);
  std::vector<std::vector<float>> obs(2);
  std::vector<double> before(2), cloned(2);
  testing::ThreadRanks ranks(2);
  ranks.run([&](int k, Communicator& comm) {
    // The same episodes on both ranks (the run gives each its own, taskphase.mpi.seed): where
    // the ranks' states differ, the agent's own streams made the difference.
    VecEnv env(std::make_unique<testing::TinyTask>(TinyKind::reach, N), 11, 1);
    Agent a(def, env, &comm);
    if (k == 0) a.behaviour_clone(bc);
    before[k] = a.policy().checksum();
    a.share_learner();
    cloned[k] = a.policy().checksum();
    for (int i = 0; i < 2; ++i) a.iterate(it);
    params[k] = a.policy().params();
    obs[k] = std::vector<float>(env.obs(), env.obs() + size_t(N) * env.obs_dim());
  });
  EXPECT_NE(before[0], before[1]);  // the clone moved rank 0's parameters
  EXPECT_EQ(cloned[0], cloned[1]);
  EXPECT_EQ(params[0], params[1]);
  EXPECT_NE(obs[0], obs[1]);

  // Rank 0's streams are a single process's.
  std::vector<std::vector<uint8_t>> cks;
  for (bool with : {false, true}) {
    VecEnv env(std::make_unique<testing::TinyTask>(TinyKind::reach, N), 11, 1);
    Agent a(def, env, with ? &single_process() : nullptr);
    for (int i = 0; i < 2; ++i) a.iterate(it);
    cks.push_back(a.checkpoint());
  }
  EXPECT_EQ(cks[0], cks[1]);
}

}  // namespace
}  // namespace tp
