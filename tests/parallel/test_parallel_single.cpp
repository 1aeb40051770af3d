// The single-process communicator leaves PPO as it was; rank summaries merge as one batch.
#include <gtest/gtest.h>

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

// A communicator of one rank that counts the collectives it is asked for: with one rank the
// learner must not ask for any (its code path is the one from before data-parallel training).
class CountingSingle final : public Communicator {
 public:
  int calls = 0;
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void allreduce_sum(std::span<double>) override { ++calls; }
  void allreduce_sum(std::span<float>) override { ++calls; }
  void allgather(std::span<const double> mine, std::span<double> all) override {
    ++calls;
    std::copy(mine.begin(), mine.end(), all.begin());
  }
  std::vector<std::vector<uint8_t>> allgather_bytes(std::span<const uint8_t> mine) override {
    ++calls;
    return {std::vector<uint8_t>(mine.begin(), mine.end())};
  }
  void broadcast(std::span<uint8_t>) override { ++calls; }
  void barrier() override { ++calls; }
};

TEST(ParallelSingle, OneRankCommunicatorIsBitIdenticalToNone) {
  for (const char* topo : {"shared", "separate"}) {
    const Config c = testing::parallel_ppo_config(topo, 64, 2);
    PpoOnTinyTask a(TinyKind::reach, 16, c, 1, 0.5, 11), b(TinyKind::reach, 16, c, 1, 0.5, 11),
        d(TinyKind::reach, 16, c, 1, 0.5, 11);
    CountingSingle counting;
    b.ppo->set_communicator(&single_process());
    d.ppo->set_communicator(&counting);
    for (int it = 0; it < 3; ++it) {
      PpoStats st[3];
      PpoOnTinyTask* runs[3] = {&a, &b, &d};
      for (int k = 0; k < 3; ++k) {
        runs[k]->collector->collect(*runs[k]->env, runs[k]->ppo->policy(), runs[k]->mixer.get(), 16,
                                    runs[k]->ro);
        st[k] = runs[k]->ppo->update(runs[k]->ro);
      }
      EXPECT_GT(a.ro.demo_share(), 0.2);  // the demonstrator term is exercised
      for (int k = 1; k < 3; ++k) {
        EXPECT_EQ(st[k].total_loss, st[0].total_loss) << topo;
        EXPECT_EQ(st[k].explained_variance, st[0].explained_variance) << topo;
        EXPECT_EQ(st[k].reward_scale, st[0].reward_scale) << topo;
      }
    }
    EXPECT_EQ(counting.calls, 0) << topo;
    EXPECT_EQ(b.ppo->save(), a.ppo->save()) << topo;
    EXPECT_EQ(d.ppo->save(), a.ppo->save()) << topo;
  }
}

// Rows of K "ranks" summarised separately and merged in rank order give the statistics of their
// concatenation (one batch), to rounding.
TEST(ParallelSingle, MergedSummariesEqualConcatenatedBatch) {
  const int d = 3, K = 3, n = 50;
  Rng rng(5);
  std::vector<double> rows(size_t(K) * n * d), summaries(size_t(K) * (2 * d + 1));
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = rng.normal() * (1 + i % d) + 10.0 * (i % d);
  for (int k = 0; k < K; ++k)
    RunningMeanStd::summarize(&rows[size_t(k) * n * d], n, d, &summaries[size_t(k) * (2 * d + 1)]);
  RunningMeanStd whole(d), merged(d);
  whole.update(rows.data(), K * n);
  merged.merge_summaries(summaries.data(), K);
  EXPECT_EQ(merged.count(), whole.count());
  for (int j = 0; j < d; ++j) {
    EXPECT_NEAR(merged.mean()[j], whole.mean()[j], 1e-12 * (1 + std::abs(whole.mean()[j])));
    EXPECT_NEAR(merged.var()[j], whole.var()[j], 1e-12 * whole.var()[j]);
  }
  // An empty rank's summary changes nothing.
  std::vector<double> with_empty = summaries;
  RunningMeanStd::summarize(rows.data(), 0, d, &with_empty[0]);
  RunningMeanStd a(d), b(d);
  a.merge_summaries(with_empty.data() + (2 * d + 1), K - 1);
  b.merge_summaries(with_empty.data(), K);
  EXPECT_EQ(a.mean(), b.mean());
  EXPECT_EQ(a.var(), b.var());
}

}  // namespace
}  // namespace tp
