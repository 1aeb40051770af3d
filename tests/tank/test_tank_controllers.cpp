// The red opponent and the blue demonstrator in constructed situations (spec §11, §12).
#include <gtest/gtest.h>

#include <cmath>

#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

using namespace testing;

struct Scene {
  std::unique_ptr<TankDomain> d;
  TankSnapshot s;
  explicit Scene(bool opponent = true) {
    TankOptions o;
    o.opponent = opponent;
    d = make_tank(1, o);
    d->reset(0, 5, nullptr);
    s = d->snapshot(0);
  }
  std::array<float, 3> demo() {
    d->restore(0, s);
    std::array<float, 3> a;
    d->demonstrate(0, 1, a.data());
    return a;
  }
};

double angle_to(double dx, double dy) {
  return std::atan2(dy, dx) * 180.0 / M_PI;
}

TEST(TankDemonstrator, DeadBlueDoesNothing) {
  Scene sc;
  pose(sc.s.tank[kBlue], -50.0, -50.0, 0.0);
  sc.s.tank[kBlue].dead = 1;
  EXPECT_EQ(sc.demo(), (std::array<float, 3>{-1.0f, 0.0f, -1.0f}));
}

TEST(TankDemonstrator, CarrierHeadsHomeWithoutFiring) {
  Scene sc;
  pose(sc.s.tank[kBlue], 400.0, 400.0, 0.0);
  pose(sc.s.tank[kRed], 450.0, 420.0, 0.0);  // an enemy in fire range is ignored
  sc.s.tank[kBlue].carrying = 1;
  sc.s.flag[kRed].carrier = kBlue;
  const auto a = sc.demo();
  EXPECT_EQ(a[0], 1.0f);   // full speed
  EXPECT_EQ(a[1], -1.0f);  // home (60, 60) is at -135 degrees: full left turn
  EXPECT_EQ(a[2], -1.0f);
}

TEST(TankDemonstrator, EnemyInFireRangeIsChasedAndFiredAtEvenWhileReloading) {
  Scene sc;
  pose(sc.s.tank[kBlue], 400.0, 400.0, 20.0);
  pose(sc.s.tank[kRed], 500.0, 450.0, 0.0);
  sc.s.tank[kBlue].reload = 40;
  const auto a = sc.demo();
  EXPECT_EQ(a[0], 1.0f);
  const double theta = std::round((angle_to(100.0, 50.0) - 20.0) * 100.0) / 100.0;
  EXPECT_FLOAT_EQ(a[1], static_cast<float>(theta / 7.0));
  EXPECT_EQ(a[2], 1.0f);
}

TEST(TankDemonstrator, EnemyInSightButOutOfRangeIsChasedWithoutFire) {
  Scene sc;
  pose(sc.s.tank[kBlue], 100.0, 400.0, 0.0);
  pose(sc.s.tank[kRed], 500.0, 200.0, 0.0);  // 447 px away
  const auto a = sc.demo();
  EXPECT_EQ(a[1], -1.0f);  // red is up and to the right: turn left (negative)
  EXPECT_EQ(a[2], -1.0f);
}

TEST(TankDemonstrator, WithoutEnemyInSightItGoesForTheRedFlag) {
  Scene sc;
  pose(sc.s.tank[kBlue], 100.0, 100.0, 45.0);
  pose(sc.s.tank[kRed], 100.0, 750.0, 0.0);  // 650 px: out of sight
  const auto a = sc.demo();
  EXPECT_EQ(a[0], 1.0f);
  EXPECT_EQ(a[1], 0.0f);  // the flag at (740, 740) lies exactly at 45 degrees
  EXPECT_EQ(a[2], -1.0f);
}

TEST(TankDemonstrator, DeadEnemyIsIgnoredAndAxisAlignedTargetsGiveZeroTurn) {
  Scene sc;
  pose(sc.s.tank[kBlue], 740.0, 300.0, 10.0);
  pose(sc.s.tank[kRed], -50.0, -50.0, 0.0);
  sc.s.tank[kRed].dead = 1;
  const auto a = sc.demo();
  EXPECT_EQ(a[1], 0.0f);  // |dx| <= 1: no turn (red's autopilot would keep its last turn)
  EXPECT_EQ(a[0], 1.0f);
}

TEST(TankDemonstrator, SlowsDownInsideTheAutopilotZone) {
  Scene sc;
  pose(sc.s.tank[kBlue], 740.0 - 12.0, 740.0 - 16.0, 0.0);  // 20 px from the red flag
  pose(sc.s.tank[kRed], -50.0, -50.0, 0.0);
  sc.s.tank[kRed].dead = 1;
  const auto a = sc.demo();
  const double speed = std::round(4.0 * 20.0 / 47.589860185110616 * 100.0) / 100.0;
  EXPECT_FLOAT_EQ(a[0], static_cast<float>(2.0 * speed / 4.0 - 1.0));
}

TEST(TankRedAI, FiresWithoutAimingWhenBlueIsWithin300) {
  Scene sc;
  pose(sc.s.tank[kBlue], 400.0, 650.0, 0.0);
  pose(sc.s.tank[kRed], 400.0, 400.0, 270.0);  // facing away from blue (250 px below)
  sc.d->restore(0, sc.s);
  step1(*sc.d, kIdle);
  const TankSnapshot s = sc.d->snapshot(0);
  ASSERT_EQ(s.tank[kRed].shots, 1);
  ASSERT_EQ(s.bullet_count, 1);
  EXPECT_EQ(s.bullet[0].owner, kRed);
  EXPECT_LT(s.bullet[0].y, 400.0 - 53.0);  // flies off along red's own heading
}

TEST(TankRedAI, OpponentFireParameterAndOpponentOff) {
  for (int mode = 0; mode < 2; ++mode) {
    Scene sc(mode == 0);
    pose(sc.s.tank[kBlue], 420.0, 650.0, 0.0);
    pose(sc.s.tank[kRed], 400.0, 400.0, 270.0);
    sc.d->restore(0, sc.s);  // snapshots carry the runtime parameters, so set them afterwards
    if (mode == 0) sc.d->set_param(0, "opponent_fire", 0);
    step_n(*sc.d, kIdle, 5);
    const TankSnapshot s = sc.d->snapshot(0);
    EXPECT_EQ(s.tank[kRed].shots, 0);
    if (mode == 1) {  // idle: never moves
      EXPECT_EQ(s.tank[kRed].x, 400.0);
      EXPECT_EQ(s.tank[kRed].y, 400.0);
    } else {
      EXPECT_NE(s.tank[kRed].heading, 270.0);  // still turns toward blue
    }
  }
}

TEST(TankRedAI, SteersAtBluesPostMovePosition) {
  Scene sc;
  pose(sc.s.tank[kRed], 400.0, 400.0, 0.0);
  pose(sc.s.tank[kBlue], 450.0, 402.0, 270.0);  // blue drives up by 4 px in this step
  sc.d->restore(0, sc.s);
  sc.d->set_param(0, "opponent_fire", 0);
  step1(*sc.d, kAhead);
  const TankSnapshot s = sc.d->snapshot(0);
  ASSERT_NEAR(s.tank[kBlue].y, 398.0, 1e-9);
  const double expected = std::round(angle_to(50.0, -2.0) * 100.0) / 100.0;  // -2.29 degrees
  EXPECT_DOUBLE_EQ(s.tank[kRed].turn, expected);
  // The range test used the pre-move position; red slows inside its 47.6 px zone.
  EXPECT_DOUBLE_EQ(s.tank[kRed].speed, 4.0);
}

TEST(TankRedAI, KeepsItsPreviousTurnWhenAxisAlignedWithItsDestination) {
  Scene sc;
  pose(sc.s.tank[kBlue], -50.0, -50.0, 0.0);
  sc.s.tank[kBlue].dead = 1;
  pose(sc.s.tank[kRed], 400.0, 700.0, 0.0);
  sc.s.tank[kRed].turn = 5.0;
  sc.s.tank[kRed].dest_x = 400.0;  // where blue died, straight above red
  sc.s.tank[kRed].dest_y = 100.0;
  sc.d->restore(0, sc.s);
  step1(*sc.d, kIdle);
  const TankSnapshot s = sc.d->snapshot(0);
  EXPECT_EQ(s.tank[kRed].turn, 5.0);
  EXPECT_EQ(s.tank[kRed].heading, 5.0);
}

TEST(TankRedAI, CarrierReturnsToItsBaseAndSlowsNearTheDestination) {
  Scene sc;
  pose(sc.s.tank[kBlue], 100.0, 100.0, 0.0);
  pose(sc.s.tank[kRed], 300.0, 700.0, 0.0);
  sc.s.tank[kRed].carrying = 1;
  sc.s.flag[kBlue].carrier = kRed;
  sc.d->restore(0, sc.s);
  step1(*sc.d, kIdle);
  TankSnapshot s = sc.d->snapshot(0);
  EXPECT_DOUBLE_EQ(s.tank[kRed].turn, std::round(angle_to(440.0, 40.0) * 100.0) / 100.0);
  // A destination 20 px away: speed round2(4 * 20 / 47.59).
  s.tank[kRed].carrying = 0;
  s.flag[kBlue].carrier = kNoCarrier;
  pose(s.tank[kRed], 400.0, 400.0, 0.0);
  s.tank[kRed].dest_x = 412.0;
  s.tank[kRed].dest_y = 416.0;
  s.tank[kRed].dest_blue = 0;
  pose(s.tank[kBlue], -50.0, -50.0, 0.0);
  s.tank[kBlue].dead = 1;
  sc.d->restore(0, s);
  step1(*sc.d, kIdle);
  s = sc.d->snapshot(0);
  EXPECT_DOUBLE_EQ(s.tank[kRed].speed, std::round(4.0 * 20.0 / 47.589860185110616 * 100.0) / 100.0);
}

// The released AI is built before the flags exist, so it has no enemy flag to go for: it chases
// blue wherever blue is, and fires only inside 300 px.
TEST(TankRedAI, ChasesBlueAtAnyRangeAndNeverHeadsForTheFlag) {
  Scene sc;
  pose(sc.s.tank[kBlue], 100.0, 600.0, 0.0);  // 707 px away, far from the blue flag
  pose(sc.s.tank[kRed], 800.0, 700.0, 190.0);
  sc.d->restore(0, sc.s);
  step1(*sc.d, kIdle);
  const TankSnapshot s = sc.d->snapshot(0);
  EXPECT_EQ(s.tank[kRed].dest_blue, 1);
  EXPECT_EQ(s.tank[kRed].shots, 0);
  // Blue lies 1.87 degrees to red's right; the flag at (60, 60) would need the full +7.
  const double to_blue = std::round((angle_to(-700.0, -100.0) + 170.0) * 100.0) / 100.0;
  EXPECT_NEAR(to_blue, -1.87, 1e-9);
  EXPECT_DOUBLE_EQ(s.tank[kRed].turn, to_blue);
}

TEST(TankRedAI, WhileBlueIsDeadItHoldsWhereBlueDied) {
  Scene sc;
  pose(sc.s.tank[kBlue], 400.0, 600.0, 0.0);
  pose(sc.s.tank[kRed], 400.0, 350.0, 90.0);  // 250 px above blue, facing it: fires at once
  sc.d->restore(0, sc.s);
  int died = -1;
  for (int t = 0; t < 60 && died < 0; ++t) {
    step1(*sc.d, kIdle);
    if (sc.d->snapshot(0).tank[kBlue].dead) died = t;
  }
  ASSERT_GE(died, 0);
  TankSnapshot s = sc.d->snapshot(0);
  EXPECT_EQ(s.tank[kRed].dest_blue, 0);
  EXPECT_EQ(s.tank[kRed].dest_x, 400.0);
  EXPECT_EQ(s.tank[kRed].dest_y, 600.0);
  // It drives there and stops: no flag, no return home.
  step_n(*sc.d, kIdle, 90);
  s = sc.d->snapshot(0);
  ASSERT_EQ(s.tank[kBlue].dead, 1);
  EXPECT_NEAR(s.tank[kRed].x, 400.0, 1.0);
  EXPECT_NEAR(s.tank[kRed].y, 600.0, 48.0);
  EXPECT_LT(s.tank[kRed].speed, 4.0);
  EXPECT_EQ(s.tank[kRed].carrying, 0);
}

TEST(TankRedAI, SteersAtBluesSpawnPointUntilBlueFirstMovesAfterARespawn) {
  Scene sc;
  pose(sc.s.tank[kBlue], 0.0, 50.0, 0.0);  // just respawned: a ghost not yet updated
  sc.s.tank[kBlue].ghost = 1;
  sc.s.tank[kBlue].ghost_counter = 0;
  pose(sc.s.tank[kRed], 600.0, 600.0, 200.0);
  sc.d->restore(0, sc.s);
  step1(*sc.d, kAhead);
  TankSnapshot s = sc.d->snapshot(0);
  EXPECT_EQ(s.tank[kRed].dest_blue, 0);  // held by value: (0, 50), not blue's new position
  EXPECT_EQ(s.tank[kRed].dest_x, 0.0);
  EXPECT_EQ(s.tank[kRed].dest_y, 50.0);
  step1(*sc.d, kAhead);
  s = sc.d->snapshot(0);
  EXPECT_EQ(s.tank[kRed].dest_blue, 1);
}

TEST(TankDemonstrator, MirrorMatchIsAnEvenDuel) {
  // The demonstrator mirrors red, so a full episode is an even exchange of kills.
  TankOptions o;
  auto d = make_tank(1, o);
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    d->reset(0, seed, nullptr);
    std::vector<float> obs(136);
    float a[3], r;
    uint8_t term, trunc;
    for (int t = 0; t < 20480; ++t) {
      d->demonstrate(0, 1, a);
      d->step(0, 1, a, obs.data(), &r, &term, &trunc);
    }
    const TankSnapshot s = d->snapshot(0);
    // Measured on seeds 1-4: 80-84 deaths a side, at most 4 apart. Neither tank ever gets
    // through to the other's flag, so the even score is 0 to 0 rather than a balance of
    // captures: asserting the difference alone would hold for any game without captures.
    EXPECT_GT(s.tank[kBlue].deaths, 60) << "seed " << seed;
    EXPECT_GT(s.tank[kRed].deaths, 60) << "seed " << seed;
    EXPECT_LE(std::abs(s.tank[kBlue].deaths - s.tank[kRed].deaths), 8) << "seed " << seed;
    EXPECT_EQ(s.tank[kBlue].captures, 0) << "seed " << seed;
    EXPECT_EQ(s.tank[kRed].captures, 0) << "seed " << seed;
    EXPECT_EQ(trunc, 1);
  }
}

}  // namespace
}  // namespace tp::tank
