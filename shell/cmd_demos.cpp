// `taskphase demos DOMAIN -n EPISODES -o demos.npz`: the scripted demonstrator's episodes in
// imitation's trajectory layout.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "batch/vec_env.h"
#include "core/config.h"
#include "engine/registry.h"
#include "learners/demonstrations.h"
#include "shell/commands.h"

namespace tp::shell {
namespace {

int demos_main(int argc, char** argv) {
  std::string domain, out;
  long long episodes = 0, envs = 16, seed = 1, threads = 1;
  Config options;
  auto number = [&](const char* flag, int& i, long long& v, long long lo, long long hi) {
    if (i + 1 >= argc) throw ConfigError(std::string(flag) + " needs a number");
    char* end = nullptr;
    v = std::strtoll(argv[++i], &end, 10);
    if (*end != '\0' || v < lo || v > hi)
      throw ConfigError(std::string(flag) + " must be a whole number in [" + std::to_string(lo) +
                        ", " + std::to_string(hi) + "], got '" + argv[i] + "'");
  };
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "-n" || a == "--episodes") {
        number("-n", i, episodes, 1, 1 << 24);
      } else if (a == "--envs") {
        number("--envs", i, envs, 1, 1 << 16);
      } else if (a == "--seed") {
        number("--seed", i, seed, 0, (1LL << 53));
      } else if (a == "--threads") {
        number("--threads", i, threads, 1, 256);
      } else if (a == "-o" || a == "--output") {
        if (i + 1 >= argc) throw ConfigError("-o needs a file name");
        out = argv[++i];
      } else if (a.find('=') != std::string::npos && a[0] != '-') {
        options.set_parsed(a.substr(0, a.find('=')), a.substr(a.find('=') + 1));
      } else if (a.size() > 1 && a[0] == '-') {
        throw ConfigError("unknown option '" + a + "' (see taskphase demos --help)");
      } else if (domain.empty()) {
        domain = a;
      } else {
        throw ConfigError("unexpected argument '" + a + "'");
      }
    }
    if (domain.empty() || episodes < 1 || out.empty())
      throw ConfigError("usage: taskphase demos DOMAIN -n EPISODES -o demos.npz");
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "taskphase demos: %s\n", e.what());
    return 2;
  }
  try {
    const int n = static_cast<int>(std::min(envs, episodes));
    VecEnv env(make_domain(domain, n, options), static_cast<uint64_t>(seed), int(threads));
    const Demonstrations d = record_demonstrations(env, domain, episodes);
    write_demonstrations(d, out);
    std::printf("wrote %s: %d episodes of %s, %lld steps\n", out.c_str(), d.trajectories(),
                domain.c_str(), static_cast<long long>(d.steps()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taskphase demos: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace

extern const Command command_demos{
    "demos", "DOMAIN -n EPISODES -o demos.npz [--envs N] [--seed S] [--threads T] [key=value ...]",
    "write the scripted demonstrator's episodes",
    "Plays the domain's scripted demonstrator on N instances (default 16; instance i's episode k\n"
    "seeded from (S, i, k)) until EPISODES episodes have ended, and writes them in the order they\n"
    "ended in imitation's trajectory layout: obs (each trajectory's observations, one row more\n"
    "than its actions: the last is the episode's final observation), acts, rews, terminal (ended\n"
    "by the task, not the time limit) and indices (where acts splits between trajectories; obs\n"
    "splits at indices + 1, 2, ...); goal-conditioned domains add achieved_goals (the goal\n"
    "achieved at every obs row, which HER relabels with). key=value pairs are domain options\n"
    "(episode_steps=2048). The file feeds demos=PATH of reward phasing, the warm start and her.\n",
    demos_main};

}  // namespace tp::shell
