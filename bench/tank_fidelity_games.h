// The tank under perturbed play: games of blue's demonstrator with a share p of its steps replaced
// by uniform random actions (the reference Runner's injection) against red's AI, summarised per
// game. Shared by bench/tank_fidelity.cpp and the fidelity test.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "batch/evaluate.h"
#include "engine/tank/tank_domain.h"

namespace tp::tank {

struct PerturbedGames {
  double p = 0.0;
  int games = 0;
  // Per game: mean and standard error of each episode statistic, in DomainSpec::episode_keys
  // order (blue_captures, red_captures, blue_deaths, red_deaths, score, blue_pickups,
  // red_pickups, blue_shots, red_shots, steps).
  std::vector<std::string> keys;
  std::vector<double> mean, se;
  int games_won = 0, games_lost = 0;  // score > 0, score < 0

  double mean_of(const std::string& key) const {
    for (size_t k = 0; k < keys.size(); ++k)
      if (keys[k] == key) return mean[k];
    return NAN;
  }
};

// `games` games of `episode_steps` steps; game g is instance g's first episode of a batch seeded
// with `seed`, so the games do not depend on `threads`.
inline PerturbedGames play_perturbed(double p, int games, uint64_t seed, int threads,
                                     int episode_steps = kDefaultEpisodeSteps) {
  EvaluateDef def;
  def.episodes = games;
  def.seed = seed;
  def.threads = threads;
  TankOptions o;
  o.episode_steps = episode_steps;
  const auto domain = [&](int n) -> std::unique_ptr<Domain> {
    return std::make_unique<TankDomain>(n, o);
  };
  const Evaluation ev = evaluate(domain, def, [&](VecEnv& env) -> std::shared_ptr<BatchPolicy> {
    return make_stochastic_demonstrator(env.domain(), env.size(), seed, p, &env.pool());
  });
  PerturbedGames r;
  r.p = p;
  r.games = games;
  r.keys = ev.episode_keys;
  const size_t K = r.keys.size();
  r.mean.assign(K, 0.0);
  r.se.assign(K, 0.0);
  size_t score_at = 0;
  while (score_at < K && r.keys[score_at] != "score") ++score_at;
  for (const EpisodeRecord& e : ev.episodes) {
    for (size_t k = 0; k < K; ++k) r.mean[k] += e.info[k] / games;
    const double score = e.info[score_at];
    r.games_won += score > 0;
    r.games_lost += score < 0;
  }
  for (const EpisodeRecord& e : ev.episodes) {
    for (size_t k = 0; k < K; ++k) r.se[k] += (e.info[k] - r.mean[k]) * (e.info[k] - r.mean[k]);
  }
  for (size_t k = 0; k < K; ++k)
    r.se[k] = games > 1 ? std::sqrt(r.se[k] / (games - 1) / games) : 0.0;
  return r;
}

}  // namespace tp::tank
