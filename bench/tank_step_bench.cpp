// Tank domain throughput and per-episode statistics, driving the Domain directly with the batch
// thread pool.
//
//   tank_step_bench [--n 4096] [--threads 2] [--steps 2000] [--policy random|demonstrator|idle]
//   (the built-in policies of batch/builtin_policies.h, acting for all instances each step)
//                   [--collision_mode centre_distance|box2d_circles|box2d_true_shapes]
//   tank_step_bench --episodes 7 --seed 1 --policy demonstrator   (one full episode per seed)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "batch/builtin_policies.h"
#include "batch/thread_pool.h"
#include "core/rng.h"
#include "engine/tank/tank_domain.h"

using tp::tank::TankDomain;

int main(int argc, char** argv) {
  int n = 4096, threads = 2, steps = 2000, episodes = 0;
  uint64_t seed = 1;
  std::string policy = "random", mode = "centre_distance";
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a];
    const char* v = argv[a + 1];
    if (k == "--n")
      n = std::atoi(v);
    else if (k == "--threads")
      threads = std::atoi(v);
    else if (k == "--steps")
      steps = std::atoi(v);
    else if (k == "--episodes")
      episodes = std::atoi(v);
    else if (k == "--seed")
      seed = std::strtoull(v, nullptr, 10);
    else if (k == "--policy")
      policy = v;
    else if (k == "--collision_mode")
      mode = v;
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (!tp::is_builtin_policy_name(policy)) {
    std::fprintf(stderr, "--policy must be %s\n", tp::builtin_policy_names());
    return 2;
  }
  tp::tank::TankOptions opt;
  opt.collision_mode = tp::tank::parse_collision_mode(mode);
  if (episodes > 0) n = episodes, steps = opt.episode_steps;
  TankDomain d(n, opt);
  const int dim = d.spec().observation.dim();
  std::vector<float> act(3 * static_cast<size_t>(n)), obs(static_cast<size_t>(n) * dim), rew(n);
  std::vector<uint8_t> term(n), trunc(n);
  std::vector<float> logp(n), value(n);
  std::vector<int64_t> episode(n, 0);
  for (int i = 0; i < n; ++i) d.reset(i, tp::derive_seed(seed, i, 0), obs.data());
  tp::ThreadPool pool(threads);
  auto pi = tp::make_builtin_policy(tp::builtin_policy_from_name(policy), d, n, seed, &pool);
  std::vector<double> info(d.spec().episode_keys.size());
  auto run = [&](int count) {
    for (int s = 0; s < count; ++s) {
      pi->act(obs.data(), n, nullptr, true, act.data(), logp.data(), value.data());
      pool.parallel_for(n, 1, [&](int, int b, int e) {
        d.step(b, e, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
        if (episodes > 0) return;
        for (int i = b; i < e; ++i) {  // auto-reset, as the batch does
          if (trunc[i]) d.reset(i, tp::derive_seed(seed, i, ++episode[i]), obs.data());
        }
      });
    }
  };
  if (episodes > 0) {
    run(steps);
    std::printf("policy=%s seed=%llu episode_steps=%d\n", policy.c_str(),
                static_cast<unsigned long long>(seed), steps);
    std::printf("%-9s", "instance");
    for (const auto& k : d.spec().episode_keys) std::printf(" %13s", k.c_str());
    std::printf("\n");
    std::vector<double> sum(info.size(), 0.0);
    for (int i = 0; i < n; ++i) {
      d.episode_info(i, info.data());
      std::printf("%-9d", i);
      for (size_t k = 0; k < info.size(); ++k) {
        std::printf(" %13g", info[k]);
        sum[k] += info[k];
      }
      std::printf("\n");
    }
    std::printf("%-9s", "mean");
    for (double v : sum) std::printf(" %13.2f", v / n);
    std::printf("\n");
    return 0;
  }
  run(std::max(1, steps / 10));  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  run(steps);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("tank n=%d threads=%d policy=%s collision_mode=%s steps=%d seconds=%.3f\n", n,
              threads, policy.c_str(), mode.c_str(), steps, sec);
  std::printf("env_steps_per_s=%.0f\n", static_cast<double>(n) * steps / sec);
  return 0;
}
