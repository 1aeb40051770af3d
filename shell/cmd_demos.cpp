// `taskphase demos DOMAIN -n EPISODES -o demos.npz`: the scripted demonstrator's episodes in
// imitation's trajectory layout.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "batch/vec_env.h"
#include "core/config.h"
#include "core/npz.h"
#include "engine/registry.h"
#include "shell/commands.h"

namespace tp::shell {
namespace {

struct Trajectory {
  std::vector<float> obs, acts, rews;  // obs has one row more than acts
  bool terminal = false;
};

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
    const int od = env.obs_dim(), ad = env.act_dim();
    env.reset();
    std::vector<Trajectory> open(n), done;
    for (int i = 0; i < n; ++i)
      open[i].obs.assign(env.obs() + size_t(i) * od, env.obs() + size_t(i + 1) * od);
    std::vector<float> act(size_t(n) * ad);
    // Episodes in the order they end (step, then instance): the first EPISODES to end.
    while (static_cast<long long>(done.size()) < episodes) {
      env.demonstrate(act.data());
      env.step(act.data());
      for (int i = 0; i < n && static_cast<long long>(done.size()) < episodes; ++i) {
        Trajectory& t = open[i];
        t.acts.insert(t.acts.end(), act.begin() + size_t(i) * ad, act.begin() + size_t(i + 1) * ad);
        t.rews.push_back(env.reward()[i]);
        const bool end = env.terminated()[i] || env.truncated()[i];
        const float* next = end ? env.final_obs() : env.obs();
        t.obs.insert(t.obs.end(), next + size_t(i) * od, next + size_t(i + 1) * od);
        if (!end) continue;
        t.terminal = env.terminated()[i] != 0;
        done.push_back(std::move(t));
        open[i] = Trajectory{};
        open[i].obs.assign(env.obs() + size_t(i) * od, env.obs() + size_t(i + 1) * od);
      }
    }
    std::vector<float> obs, acts, rews;
    std::vector<uint8_t> terminal;
    std::vector<int64_t> indices;  // split points of acts between trajectories (imitation's)
    int64_t steps = 0;
    for (size_t k = 0; k < done.size(); ++k) {
      if (k) indices.push_back(steps);
      obs.insert(obs.end(), done[k].obs.begin(), done[k].obs.end());
      acts.insert(acts.end(), done[k].acts.begin(), done[k].acts.end());
      rews.insert(rews.end(), done[k].rews.begin(), done[k].rews.end());
      terminal.push_back(done[k].terminal);
      steps += static_cast<int64_t>(done[k].rews.size());
    }
    NpzWriter npz;
    npz.add("obs", obs, {static_cast<int>(obs.size() / od), od});
    npz.add("acts", acts, {static_cast<int>(steps), ad});
    npz.add("rews", rews, {static_cast<int>(steps)});
    npz.add_bools("terminal", terminal, {static_cast<int>(terminal.size())});
    npz.add_int64("indices", indices, {static_cast<int>(indices.size())});
    npz.add_text("domain", domain);
    npz.write(out);
    std::printf("wrote %s: %zu episodes of %s, %lld steps\n", out.c_str(), done.size(),
                domain.c_str(), static_cast<long long>(steps));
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
    "splits at indices + 1, 2, ...). key=value pairs are domain options (episode_steps=2048).\n",
    demos_main};

}  // namespace tp::shell
