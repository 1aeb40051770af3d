// `taskphase bench offpolicy`: the DDPG/TD3 update's timing workloads, as the PyTorch peer's.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "bench/timing/bench_timing.h"
#include "bench/timing/off_policy_bench.h"
#include "bench/timing/ppo_bench.h"
#include "shell/commands.h"

namespace tp::shell {
namespace {

const char* kUsage =
    "[--seed S] [--reps N] [--seconds T] [--precision fp32|bf16] [--quick] [--wait-idle S]";
const char* kHelp =
    "Times the off-policy update on the workloads of the PyTorch peer (bench/torch_off_policy.py)\n"
    "and prints one `name key=value ...` line each:\n"
    "  taskphase_td3_update_256x256x256_b256              SAIL's TD3 update on the arm\n"
    "  taskphase_ddpg_her_update_256x256x256_b1024_d128   HER with demonstrations' DDPG update\n"
    "with updates_per_s, samples_per_s, ms_per_update, gflop_per_s (matrix products only) and\n"
    "other_load_cores (CPU used by other processes meanwhile). The update runs on one thread.\n"
    "Medians of N repetitions of at least T seconds (default 5 x 1 s).\n\n"
    "options:\n"
    "  --seed S      seed of the networks and the synthetic batch (default 12345)\n"
    "  --reps N      repetitions (default 5)\n"
    "  --seconds T   minimum seconds per repetition (default 1)\n"
    "  --precision P fp32 (default) or bf16: every workload in fp32, then with bf16 products\n"
    "                (lines ending in _bf16)\n"
    "  --quick       one repetition of 0.3 s\n"
    "  --wait-idle S before each workload wait up to S seconds for other load < 0.15 cores\n";

int bench_offpolicy_main(int argc, char** argv) {
  OffPolicyBenchOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase bench offpolicy: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](double lo, double hi) {
      const char* v = value();
      char* end = nullptr;
      const double x = std::strtod(v, &end);
      if (end == v || *end != '\0' || !(x >= lo && x <= hi)) {
        std::fprintf(stderr, "taskphase bench offpolicy: %s %s is out of range; allowed [%g, %g]\n",
                     k.c_str(), v, lo, hi);
        std::exit(2);
      }
      return x;
    };
    if (k == "--seed") {
      o.seed = static_cast<uint64_t>(number(0, 9e15));
    } else if (k == "--reps") {
      o.reps = static_cast<int>(number(1, 1000));
    } else if (k == "--seconds") {
      o.seconds = number(0.01, 3600);
    } else if (k == "--wait-idle") {
      o.wait_idle = number(0, 3600);
    } else if (k == "--precision") {
      try {
        o.precisions = bench::precisions_to_run(value());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "taskphase bench offpolicy: %s\n", e.what());
        return 2;
      }
    } else if (k == "--quick") {
      o.reps = 1;
      o.seconds = 0.3;
    } else {
      std::fprintf(stderr, "taskphase bench offpolicy: unknown option %s (see --help)\n",
                   k.c_str());
      return 2;
    }
  }
  std::printf("# cores=%u isa=%s\n", std::thread::hardware_concurrency(), build_isa());
  run_off_policy_bench(o, stdout);
  return 0;
}

}  // namespace

extern const Command command_bench_offpolicy{
    "bench offpolicy", kUsage, "DDPG/TD3 update throughput (the PyTorch peer's workloads)", kHelp,
    bench_offpolicy_main};

}  // namespace tp::shell
