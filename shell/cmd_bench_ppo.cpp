// `taskphase bench ppo`: the learner's timing workloads, line for line like the PyTorch peer's.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

#include "bench/timing/bench_timing.h"
#include "bench/timing/ppo_bench.h"
#include "shell/commands.h"

namespace tp::shell {
namespace {

const char* kUsage =
    "[--threads N] [--arch separate|shared] [--only a,b,c] [--precision fp32|bf16] [--seed S]\n"
    "[--quick] [--wait-idle S]";
const char* kHelp =
    "Times the PPO learner on the workloads of the PyTorch peer benchmark\n"
    "(shared/anchors/torch_ppo_bench.py) and prints one `name key=value ...` line each:\n"
    "  taskphase_fwd_512x512_b20480                      (a) no-grad forward, 20480 x 64-dim obs\n"
    "  taskphase_ppo_update_512x512_b20480_mb2048_e4     (b) one PPO update, 4 epochs x 10 x 2048\n"
    "  taskphase_fwd_256x256x256_b1024                   forward of the arm network, batch 1024\n"
    "  taskphase_ppo_update_256x256x256_b1024_mb256_e10  (c) arm PPO update, 10 epochs x 4 x 256\n"
    "Each line has samples_per_s, ms_per_batch or s_per_update, gflop_per_s (matrix products\n"
    "only), other_load_cores (CPU used by other processes meanwhile; numbers taken while it is\n"
    "well above 0 are not trustworthy) and, on update lines, the parameter checksum after the\n"
    "untimed warm-up update. Medians of 7 (forward, >= 1 s), 3 (b) and 7 (c) repetitions.\n\n"
    "options:\n"
    "  --threads N   worker threads (default 2; results are identical for any N)\n"
    "  --arch A      separate (default: actor and critic MLPs, as the peer) or shared (one trunk;\n"
    "                line names end in _shared)\n"
    "  --only LIST   comma list of a, b, c (default a,b,c)\n"
    "  --precision P fp32 (default) or bf16: then every workload runs in fp32 and again with\n"
    "                bf16 products (lines ending in _bf16), each forward line beside the rate of\n"
    "                its products alone (gemm_only_gflop_per_s: OpenBLAS for fp32, oneDNN for "
    "bf16)\n"
    "  --seed S      seed of the networks and the synthetic batch (default 12345)\n"
    "  --quick       one repetition of everything\n"
    "  --wait-idle S before each section wait up to S seconds for other load < 0.15 cores\n";

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  return "unknown";
}

int bench_ppo_main(int argc, char** argv) {
  PpoBenchOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase bench ppo: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--threads") {
      const char* v = value();
      o.threads = std::atoi(v);
      if (o.threads < 1 || o.threads > 256) {
        std::fprintf(stderr,
                     "taskphase bench ppo: --threads %s is out of range; allowed [1, 256]\n", v);
        return 2;
      }
    } else if (k == "--arch") {
      const std::string v = value();
      if (v != "separate" && v != "shared") {
        std::fprintf(stderr, "taskphase bench ppo: --arch must be separate or shared (got %s)\n",
                     v.c_str());
        return 2;
      }
      o.shared = v == "shared";
    } else if (k == "--only") {
      const std::string v = value();
      o.tank_forward = v.find('a') != std::string::npos;
      o.tank_update = v.find('b') != std::string::npos;
      o.arm = v.find('c') != std::string::npos;
      for (char ch : v)
        if (ch != 'a' && ch != 'b' && ch != 'c' && ch != ',') {
          std::fprintf(stderr, "taskphase bench ppo: --only takes a comma list of a, b, c\n");
          return 2;
        }
    } else if (k == "--precision") {
      try {
        o.precisions = bench::precisions_to_run(value());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "taskphase bench ppo: %s\n", e.what());
        return 2;
      }
    } else if (k == "--seed") {
      o.seed = std::strtoull(value(), nullptr, 10);
    } else if (k == "--wait-idle") {
      const char* v = value();
      o.wait_idle = std::atof(v);
      if (!(o.wait_idle >= 0 && o.wait_idle <= 3600)) {
        std::fprintf(stderr,
                     "taskphase bench ppo: --wait-idle %s is out of range; allowed [0, 3600]\n", v);
        return 2;
      }
    } else if (k == "--quick") {
      o.reps_fwd = o.reps_update = o.reps_fetch = 1;
    } else {
      std::fprintf(stderr, "taskphase bench ppo: unknown option %s (see --help)\n", k.c_str());
      return 2;
    }
  }
  std::printf("# cpu=\"%s\" cores=%u\n", cpu_model().c_str(), std::thread::hardware_concurrency());
  run_ppo_bench(o, stdout);
  return 0;
}

}  // namespace

extern const Command command_bench_ppo{"bench ppo", kUsage,
                                       "PPO learner throughput (the PyTorch peer's workloads)",
                                       kHelp, bench_ppo_main};

}  // namespace tp::shell
