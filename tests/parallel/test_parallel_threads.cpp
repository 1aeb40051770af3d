// Data-parallel PPO on ranks that are threads of one process (no MPI needed): 2 and 4 ranks with
// a share of the batch each against one process on the whole batch.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../learners/ppo_on_tiny_task.h"
#include "learners/ppo.h"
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

}  // namespace
}  // namespace tp
