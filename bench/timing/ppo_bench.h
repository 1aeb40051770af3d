// The PPO timing workloads shared with the PyTorch peer benchmark (learners.md §9.5).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "learners/ppo.h"

namespace tp {

// The synthetic batch every PPO timing trains on: obs ~ N(0, 1), actions sampled from the
// initial policy `pi`, adv ~ N(0, 1), returns = value + adv; the same seed gives the same bytes
// (the benchmarks' checksums compare them across builds and ranks).
struct SyntheticPpoBatch {
  int obs_dim = 0, act_dim = 0;
  std::vector<float> obs, noise, act, logp, val, adv, ret;
  // The learner's view of rows [begin, begin + count).
  PpoBatch rows(int begin, int count) const;
};
SyntheticPpoBatch make_synthetic_ppo_batch(ActorCritic& pi, int B, uint64_t seed);

struct PpoBenchOptions {
  int threads = 2;
  bool shared = false;  // --arch shared: line names end in _shared
  uint64_t seed = 12345;
  int reps_fwd = 7, reps_update = 3, reps_fetch = 7;
  bool tank_forward = true, tank_update = true, arm = true;
  double wait_idle = 0;  // before each section wait up to this many seconds for a quiet machine
  // The precisions each workload runs in, one after the other (--precision bf16: fp32, then
  // bf16, whose line names end in _bf16, each beside its own product rate).
  std::vector<Precision> precisions = {Precision::fp32};
};

// Runs the workloads and prints one `name key=value ...` line per measurement to `out`:
// taskphase_fwd_512x512_b20480, taskphase_ppo_update_512x512_b20480_mb2048_e4,
// taskphase_fwd_256x256x256_b1024, taskphase_ppo_update_256x256x256_b1024_mb256_e10.
void run_ppo_bench(const PpoBenchOptions& opt, std::FILE* out);

// GFLOP/s of the BLAS alone on the forward products of MLPs (each network given by its widths
// {in, hidden..., out}) over `batch` columns, no bias or activation, the networks spread over the
// pool's threads as the learners' lanes spread actor and critic: the rate a learner's passes are
// held to (docs/benchmarks.md). Best of `reps` after a warm-up.
double blas_mlp_gflops(const std::vector<std::vector<int>>& nets, int batch, ThreadPool& pool,
                       int reps, Precision precision = Precision::fp32);

// The instruction set this build targets ("avx512", "avx2", "sse2", ...).
const char* build_isa();

}  // namespace tp
