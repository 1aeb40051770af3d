// The off-policy update's timing workloads shared with the PyTorch peer
// (bench/torch_off_policy.py).
#pragma once

#include <cstdint>
#include <cstdio>
#include <vector>

#include "learners/gemm.h"

namespace tp {

struct OffPolicyBenchOptions {
  uint64_t seed = 12345;
  int reps = 5;  // medians of this many timed repetitions of >= `seconds` each
  double seconds = 1.0;
  double wait_idle = 0;  // before each workload wait up to this many seconds for a quiet machine
  // Each workload runs in these precisions in turn (bf16 lines end in _bf16).
  std::vector<Precision> precisions = {Precision::fp32};
};

// Prints one `name key=value ...` line per workload to `out`:
//   taskphase_td3_update_256x256x256_b256    SAIL's TD3 update on the arm (obs 28, act 4)
//   taskphase_ddpg_her_update_256x256x256_b1024_d128  HER with demonstrations: DDPG with the
//     action penalty, clipped targets, 128 demonstration rows, the cloning loss and Q-filter
// with updates_per_s, samples_per_s (updates x batch), ms_per_update, gflop_per_s (matrix
// products only) and other_load_cores.
void run_off_policy_bench(const OffPolicyBenchOptions& opt, std::FILE* out);

}  // namespace tp
