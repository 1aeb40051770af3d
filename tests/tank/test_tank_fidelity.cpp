// The tank under perturbed play holds to the authors' released game (docs/tank.md, "Perturbed
// play, here and in the reference"): the bounds of the issue that found the difference.
#include <gtest/gtest.h>

#include "bench/tank_fidelity_games.h"

namespace tp::tank {
namespace {

// The reference at p = 0.2 (12 games): captures 0.83 / 0.42 per game, score +0.42, no game below
// 0. Here: a mean score >= 0 and at most 1.5 captures a side, over 32 games of 20480 steps.
TEST(TankFidelity, PerturbedDemonstratorHoldsItsOwnAsInTheReference) {
  const PerturbedGames r = play_perturbed(0.2, 32, 7, 2);
  EXPECT_GE(r.mean_of("score"), 0.0);
  EXPECT_LE(r.mean_of("blue_captures"), 1.5);
  EXPECT_LE(r.mean_of("red_captures"), 1.5);
  // The tanks keep meeting: deaths ~95 / 59 per game in the reference.
  EXPECT_GT(r.mean_of("blue_deaths"), 75.0);
  EXPECT_GT(r.mean_of("red_deaths"), 45.0);
}

// Uniform random blue: the reference concedes 22 captures per game (17-27 over 6 games).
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
