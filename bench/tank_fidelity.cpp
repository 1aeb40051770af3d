// The tank under perturbed play, for comparison with the authors' released game (docs/tank.md,
// "Perturbed play, here and in the reference"):
//   tank_fidelity [--games 32] [--seed 7] [--p 0,0.05,0.2,1] [--threads 2] [--steps 20480]
// Per injection share p, the per-game mean +- standard error of captures, pickups and deaths of
// both sides and the score, and how many games blue won and lost.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "bench/tank_fidelity_games.h"

int main(int argc, char** argv) {
  int games = 32, threads = 2, steps = tp::tank::kDefaultEpisodeSteps;
  unsigned long long seed = 7;
  std::vector<double> ps = {0.0, 0.05, 0.2, 1.0};
  for (int a = 1; a < argc; a += 2) {
    const std::string k = argv[a];
    if (a + 1 >= argc) {
      std::fprintf(stderr, "%s needs a value\n", k.c_str());
      return 2;
    }
    const std::string v = argv[a + 1];
    if (k == "--games") {
      games = std::atoi(v.c_str());
    } else if (k == "--seed") {
      seed = std::strtoull(v.c_str(), nullptr, 10);
    } else if (k == "--threads") {
      threads = std::atoi(v.c_str());
    } else if (k == "--steps") {
      steps = std::atoi(v.c_str());
    } else if (k == "--p") {
      ps.clear();
      std::stringstream in(v);
      for (std::string part; std::getline(in, part, ',');) ps.push_back(std::atof(part.c_str()));
    } else {
      std::fprintf(stderr, "unknown option %s; known: --games --seed --p --threads --steps\n",
                   k.c_str());
      return 2;
    }
  }
  if (games < 1 || threads < 1 || steps < 1 || ps.empty()) {
    std::fprintf(stderr, "--games, --threads and --steps must be positive, --p non-empty\n");
    return 2;
  }
  std::printf("tank perturbed play: %d games of %d steps per p, seed %llu\n", games, steps, seed);
  std::printf("%-5s %-14s %-14s %-14s %-14s %-14s %-14s %-15s %s\n", "p", "blue_captures",
              "red_captures", "blue_pickups", "red_pickups", "blue_deaths", "red_deaths", "score",
              "won/lost");
  for (double p : ps) {
    try {
      const auto r = tp::tank::play_perturbed(p, games, seed, threads, steps);
      std::printf("%-5g", p);
      for (const char* key : {"blue_captures", "red_captures", "blue_pickups", "red_pickups",
                              "blue_deaths", "red_deaths", "score"}) {
        for (size_t k = 0; k < r.keys.size(); ++k)
          if (r.keys[k] == key) std::printf(" %6.2f+-%-6.2f", r.mean[k], r.se[k]);
      }
      std::printf(" %d/%d\n", r.games_won, r.games_lost);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "p=%g: %s\n", p, e.what());
      return 2;
    }
  }
  return 0;
}
