// The tank under perturbed play holds to the authors' released game (docs/tank.md, "Perturbed
// play, here and in the reference"): the bounds of the issue that found the difference.
#include <gtest/gtest.h>

#include "bench/tank_fidelity_games.h"

namespace tp::tank {
namespace {

// The reference at p = 0.2 (64 games): captures 0.62 / 0.25 per game, score +0.38 +- 0.08, deaths
// 90.9 / 57.4. Here, on these 32 games: 0.59 / 0.38, +0.22, deaths 86.3 / 54.0 (two of them
// stalemates across an obstacle, which the reference has too). Bounds of issue 28: a mean score
// >= 0 and at most 1.5 captures a side.
TEST(TankFidelity, PerturbedDemonstratorHoldsItsOwnAsInTheReference) {
  const PerturbedGames r = play_perturbed(0.2, 32, 7, 2);
  EXPECT_GE(r.mean_of("score"), 0.0);
  EXPECT_LE(r.mean_of("blue_captures"), 1.5);
  EXPECT_LE(r.mean_of("red_captures"), 1.5);
  // The tanks keep meeting (before the fix: 36.9 / 32.7 deaths per game).
  EXPECT_GT(r.mean_of("blue_deaths"), 75.0);
  EXPECT_GT(r.mean_of("red_deaths"), 45.0);
}

// Uniform random blue: the reference concedes 20.9 +- 1.1 captures per game (16 games).
TEST(TankFidelity, UniformRandomBlueConcedesAsInTheReference) {
  const PerturbedGames r = play_perturbed(1.0, 32, 7, 2);
  EXPECT_GE(r.mean_of("red_captures"), 16.0);
  EXPECT_LE(r.mean_of("red_captures"), 29.0);
  EXPECT_EQ(r.mean_of("blue_captures"), 0.0);
}

// Unperturbed, the mirror match is an even duel without captures, as in the reference.
TEST(TankFidelity, ScriptedPlayHasNoCaptures) {
  const PerturbedGames r = play_perturbed(0.0, 8, 7, 2);
  EXPECT_EQ(r.mean_of("blue_captures"), 0.0);
  EXPECT_EQ(r.mean_of("red_captures"), 0.0);
}

TEST(TankFidelity, AnInjectionShareOutsideZeroToOneIsRefused) {
  EXPECT_THROW(play_perturbed(1.5, 1, 7, 1, 10), ConfigError);
  EXPECT_THROW(play_perturbed(-0.1, 1, 7, 1, 10), ConfigError);
}

}  // namespace
}  // namespace tp::tank
