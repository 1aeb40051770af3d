// Data-parallel PPO costs under mpirun: the gradient allreduce per update and the update time.
// usage: mpirun -np K ppo_mpi_bench [--threads N] [--reps R] [--only tank,arm]
//        [--arch separate|shared]
// Every rank trains on its 1/K of the same synthetic batch with minibatches of 1/K of the
// single-process size, so np = 1 and np = K do the same total work per update.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "batch/thread_pool.h"
#include "bench/timing/bench_timing.h"
#include "learners/ppo.h"
#include "bench/timing/ppo_bench.h"
#include "parallel/communicator.h"

namespace {

using tp::bench::median;
using tp::bench::seconds_since;

// The two preset networks' update workloads of `taskphase bench ppo` (learners/ppo_bench.cpp).
struct Workload {
  std::string tag;
  int obs, act;
  std::vector<int> hidden;
  int batch, mb, epochs;
};

void run(const Workload& w, bool shared, tp::Communicator& comm, tp::ThreadPool& pool, int reps) {
  const int K = comm.size(), me = comm.rank();
  if (w.batch % K != 0 || w.mb % K != 0) {
    if (me == 0)
      std::printf("# %s: batch %d or minibatch %d does not split over %d ranks\n", w.tag.c_str(),
                  w.batch, w.mb, K);
    return;
  }
  tp::PpoDef d;
  d.net.obs_dim = w.obs;
  d.net.act_dim = w.act;
  d.net.hidden = w.hidden;
  d.net.shared = shared;
  d.net.normalize_obs = false;
  d.net.seed = 12345;
  d.seed = 12345;
  d.epochs = w.epochs;
  d.minibatch = w.mb / K;
  d.value_loss = tp::ValueLoss::clipped;
  d.normalize_reward = false;
  tp::Ppo ppo(d, 1, &pool);
  ppo.set_communicator(&comm);
  tp::ActorCritic& pi = ppo.policy();
  const size_t n = pi.grads().size();

  // The gradient allreduce alone, on the network's gradient buffer.
  std::vector<double> t_ar;
  std::vector<float> g(n, 1.0f);
  for (int r = 0; r < std::max(reps, 1) * 10; ++r) {
    comm.barrier();
    const auto t = std::chrono::steady_clock::now();
    comm.allreduce_sum(std::span<float>(g));
    t_ar.push_back(seconds_since(t));
  }
  const int steps = w.epochs * (w.batch / w.mb);

  // The synthetic batch of `taskphase bench ppo`; this rank's rows are one contiguous 1/K.
  const int B = w.batch, Bk = B / K;
  const tp::SyntheticPpoBatch data = tp::make_synthetic_ppo_batch(pi, B, 12345);
  const tp::PpoBatch b = data.rows(me * Bk, Bk);
  ppo.train(b);  // warm-up
  std::vector<double> t_up;
  for (int r = 0; r < reps; ++r) {
    comm.barrier();
    const auto t = std::chrono::steady_clock::now();
    ppo.train(b);
    t_up.push_back(seconds_since(t));
  }
  // The slowest rank sets the pace: report the maximum over ranks of each rank's median.
  double mine[2] = {median(t_ar), median(t_up)};
  std::vector<double> all(size_t(2) * K);
  comm.allgather(mine, all);
  double ar = 0, up = 0;
  for (int k = 0; k < K; ++k) ar = std::max(ar, all[2 * k]), up = std::max(up, all[2 * k + 1]);
  if (me == 0) {
    std::printf(
        "ppo_mpi_%s%s np=%d threads=%d params=%zu allreduce_mb=%.3f allreduce_ms=%.4g "
        "allreduces_per_update=%d allreduce_s_per_update=%.4g update_s=%.4g "
        "ms_per_minibatch=%.4g total_batch=%d total_minibatch=%d epochs=%d checksum=%.10e\n",
        w.tag.c_str(), shared ? "_shared" : "", K, pool.size(), n, n * 4.0 / 1e6, ar * 1e3, steps,
        ar * steps, up, up / steps * 1e3, B, w.mb, w.epochs, pi.checksum());
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 1, reps = 3;
  bool tank = true, arm = true, shared = false;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "ppo_mpi_bench: %s needs a value\n", k.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    if (k == "--threads") {
      threads = std::atoi(v.c_str());
    } else if (k == "--reps") {
      reps = std::atoi(v.c_str());
    } else if (k == "--arch") {
      if (v != "separate" && v != "shared") {
        std::fprintf(stderr, "ppo_mpi_bench: --arch is separate or shared (got %s)\n", v.c_str());
        return 2;
      }
      shared = v == "shared";
    } else if (k == "--only") {
      tank = v.find("tank") != std::string::npos;
      arm = v.find("arm") != std::string::npos;
    } else {
      std::fprintf(stderr, "ppo_mpi_bench: unknown option %s\n", k.c_str());
      return 2;
    }
    if (threads < 1 || threads > 256 || reps < 1 || reps > 1000) {
      std::fprintf(stderr, "ppo_mpi_bench: --threads in [1, 256], --reps in [1, 1000]\n");
      return 2;
    }
  }
  auto world = tp::mpi_world();
  tp::ThreadPool pool(threads);
  if (world->rank() == 0)
    std::printf("# ppo_mpi_bench np=%d threads_per_rank=%d cores=%u\n", world->size(), threads,
                std::thread::hardware_concurrency());
  if (tank) run({"512x512", 64, 3, {512, 512}, 20480, 2048, 4}, shared, *world, pool, reps);
  if (arm) run({"256x256x256", 28, 4, {256, 256, 256}, 1024, 256, 10}, shared, *world, pool, reps);
  return 0;
}
