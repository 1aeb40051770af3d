// `taskphase bench tank|pickplace|slide`: env-steps per second of the batched core.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "batch/builtin_policies.h"
#include "batch/stepping_rate.h"
#include "batch/vec_env.h"
#include "engine/registry.h"
#include "shell/commands.h"

namespace tp::shell {
namespace {

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("model name", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  }
  return "unknown";
}

// Parses --key value pairs; returns false (after printing why) on an unknown or malformed option.
struct BenchArgs {
  int n = 4096;
  int threads = 2;
  std::string policy = "random";
  double seconds = 3.0;
  uint64_t seed = 1;
  std::vector<std::pair<std::string, std::string>> domain_opts;
};

bool parse(int argc, char** argv, BenchArgs& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase %s: %s needs a value\n", argv[0], what);
        return nullptr;
      }
      return argv[++i];
    };
    const char* v = nullptr;
    if (k == "--n") {
      if (!(v = value("--n"))) return false;
      a.n = std::atoi(v);
      if (a.n < 1 || a.n > (1 << 20)) {
        std::fprintf(stderr, "taskphase %s: --n %s is out of range; allowed [1, 1048576]\n",
                     argv[0], v);
        return false;
      }
    } else if (k == "--threads") {
      if (!(v = value("--threads"))) return false;
      a.threads = std::atoi(v);
      if (a.threads < 1 || a.threads > 256) {
        std::fprintf(stderr, "taskphase %s: --threads %s is out of range; allowed [1, 256]\n",
                     argv[0], v);
        return false;
      }
    } else if (k == "--policy") {
      if (!(v = value("--policy"))) return false;
      a.policy = v;
      if (!is_builtin_policy_name(a.policy)) {
        std::fprintf(stderr, "taskphase %s: --policy must be %s\n", argv[0],
                     builtin_policy_names());
        return false;
      }
    } else if (k == "--seconds") {
      if (!(v = value("--seconds"))) return false;
      a.seconds = std::atof(v);
      if (!(a.seconds > 0.0 && a.seconds <= 3600.0)) {
        std::fprintf(stderr, "taskphase %s: --seconds %s is out of range; allowed (0, 3600]\n",
                     argv[0], v);
        return false;
      }
    } else if (k == "--seed") {
      if (!(v = value("--seed"))) return false;
      a.seed = std::strtoull(v, nullptr, 10);
    } else if (k.find('=') != std::string::npos && k.rfind("--", 0) != 0) {
      a.domain_opts.emplace_back(k.substr(0, k.find('=')), k.substr(k.find('=') + 1));
    } else {
      std::fprintf(stderr, "taskphase %s: unknown option '%s' (see --help)\n", argv[0], k.c_str());
      return false;
    }
  }
  return true;
}

int bench_main(int argc, char** argv) {
  const std::string name = std::string(argv[0]).substr(std::strlen("bench "));
  BenchArgs a;
  if (!parse(argc, argv, a)) return 2;
  Config cfg;
  for (const auto& [k, v] : a.domain_opts) cfg.set_parsed(k, v);
  try {
    auto env = std::make_unique<VecEnv>(make_domain(name, a.n, cfg), a.seed, a.threads);
    const SteppingRate r =
        measure_stepping_rate(*env, builtin_policy_from_name(a.policy), a.seed, a.seconds);
    const int n = env->size();
    std::printf("# bench %s n=%d threads=%d policy=%s cpu=\"%s\" cores=%u\n", name.c_str(), n,
                a.threads, a.policy.c_str(), cpu_model().c_str(),
                std::thread::hardware_concurrency());
    std::printf("steps=%lld seconds=%.3f demonstrator_share=%.3f\n",
                static_cast<long long>(r.steps), r.seconds,
                r.seconds > 0 ? r.policy_seconds / r.seconds : 0.0);
    std::printf("env_steps_per_s=%.0f\n", r.steps_per_s());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taskphase %s: %s\n", argv[0], e.what());
    return 2;
  }
}

constexpr const char* kUsage =
    "[--n N] [--threads T] [--policy random|demonstrator|stochastic_demonstrator|idle] "
    "[--seconds S] [--seed S] [key=value ...]";
constexpr const char* kHelp =
    "Steps N instances of the domain for S seconds (after a short warm-up) and prints, last,\n"
    "env_steps_per_s=<number>: instance-steps per second, including observation writing and\n"
    "auto-reset. With the demonstrators their time is included (its share is printed); random\n"
    "actions are drawn ahead of the timing. key=value pairs are domain options (e.g.\n"
    "collision_mode=box2d_true_shapes).\n"
    "  --n N          instances (default 4096)\n"
    "  --threads T    worker threads (default 2)\n"
    "  --policy P     random (uniform over the action box; default), demonstrator,\n"
    "                 stochastic_demonstrator (with random injection), idle; the policies of\n"
    "                 taskphase.evaluate and render\n"
    "  --seconds S    timed duration (default 3)\n"
    "  --seed S       base seed (default 1)\n";

}  // namespace

extern const Command command_bench_tank{"bench tank", kUsage, "env-steps/s of the tank domain",
                                        kHelp, bench_main};
extern const Command command_bench_pickplace{"bench pickplace", kUsage,
                                             "env-steps/s of pick-and-place", kHelp, bench_main};
extern const Command command_bench_slide{"bench slide", kUsage, "env-steps/s of slide", kHelp,
                                         bench_main};

}  // namespace tp::shell
