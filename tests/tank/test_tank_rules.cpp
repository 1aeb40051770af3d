// Tank game rules, each against tank.md: zones, flags, reload, bullets, respawn, ghosts, blocking,
// reward.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>

#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

using namespace testing;

// A one-instance game with red idle and both tanks parked far from everything.
struct Game {
  std::unique_ptr<TankDomain> d;
  TankSnapshot s;
  explicit Game(TankOptions o = quiet_options()) : d(make_tank(1, o)) {
    d->reset(0, 11, nullptr);
    s = d->snapshot(0);
    pose(s.tank[kBlue], 150.0, 650.0, 0.0);
    pose(s.tank[kRed], 650.0, 150.0, 180.0);
  }
  void apply() { d->restore(0, s); }
  TankSnapshot now() const { return d->snapshot(0); }
};

TEST(TankRules, ResetPreRollMovesBlueFourPixelsAlongItsHeading) {
  auto d = make_tank(1, TankOptions{});
  for (uint64_t seed = 0; seed < 200; ++seed) {
    d->reset(0, seed, nullptr);
    const TankSnapshot s = d->snapshot(0);
    const double h = s.tank[kBlue].heading * M_PI / 180.0;
    ASSERT_EQ(s.tank[kBlue].heading, std::floor(s.tank[kBlue].heading));
    ASSERT_GE(s.tank[kBlue].heading, 0.0);
    ASSERT_LE(s.tank[kBlue].heading, 360.0);
    EXPECT_NEAR(s.tank[kBlue].x, std::max(4.0 * std::cos(h), 0.0), 1e-12);
    EXPECT_NEAR(s.tank[kBlue].y, 50.0 + 4.0 * std::sin(h), 1e-12);
    EXPECT_EQ(s.tank[kRed].x, 800.0);
    EXPECT_EQ(s.tank[kRed].y, 750.0);
    EXPECT_EQ(s.tank[kRed].speed, 0.0);
    EXPECT_EQ(s.tank[kBlue].speed, 4.0);
    EXPECT_EQ(s.tank[kBlue].block, 0);
  }
}

// The reference rotates with pygame 1.9.6's Vector2.rotate_ip: the angle reduced to [0, 360),
// quarter turns within FLT_EPSILON exact. A drawn heading of 360 is stored as 0, with the exact
// starting direction (1, 0); 90 gives exactly (0, 1).
TEST(TankRules, ResetHeadingsAreReducedAndQuarterTurnsAreExact) {
  auto d = make_tank(1, TankOptions{});
  int seen = 0;
  for (uint64_t seed = 0; seed < 4000; ++seed) {
    d->reset(0, seed, nullptr);
    const TankSnapshot s = d->snapshot(0);
    const auto& r = s.tank[kRed];  // red stays put in the pre-roll: its reset heading as drawn
    ASSERT_LT(r.heading, 360.0);
    if (r.heading == 0.0) {
      EXPECT_EQ(r.dir_x, 1.0);
      EXPECT_EQ(r.dir_y, 0.0);
      ++seen;
    } else if (r.heading == 90.0) {
      EXPECT_EQ(r.dir_x, -0.0);
      EXPECT_EQ(r.dir_y, 1.0);
      ++seen;
    }
  }
  EXPECT_GE(seen, 10);
}

TEST(TankRules, ATurnBelowFltEpsilonTurnsTheHeadingButNotTheDirection) {
  for (const float a1 : {1e-8f, -1e-8f, 1.6e-8f}) {  // turn = 7 * a1 degrees, below 1.19e-7
    Game g;
    g.apply();
    const TankSnapshot before = g.now();
    step1(*g.d, {-1.0f, a1, -1.0f});
    const TankSnapshot s = g.now();
    EXPECT_EQ(s.tank[kBlue].dir_x, before.tank[kBlue].dir_x) << a1;
    EXPECT_EQ(s.tank[kBlue].dir_y, before.tank[kBlue].dir_y) << a1;
  }
  Game g;
  g.apply();
  const TankSnapshot before = g.now();
  step1(*g.d, {-1.0f, 1e-6f, -1.0f});  // 7e-6 degrees: rotated
  EXPECT_NE(g.now().tank[kBlue].dir_y, before.tank[kBlue].dir_y);
}

TEST(TankRules, PickupZoneIsStrictlyInside47AndAHalf) {
  for (double dist : {47.4, 47.6}) {
    Game g;
    pose(g.s.tank[kBlue], 740.0 - dist, 740.0, 0.0);
    g.apply();
    step1(*g.d, kIdle);
    const TankSnapshot s = g.now();
    const bool picked = dist < 47.5;
    EXPECT_EQ(s.tank[kBlue].carrying, picked) << dist;
    EXPECT_EQ(s.flag[kRed].carrier, picked ? kBlue : kNoCarrier) << dist;
    EXPECT_EQ(s.tank[kBlue].pickups, picked ? 1 : 0);
    if (picked) {  // the flag rides on its carrier
      EXPECT_EQ(s.flag[kRed].x, s.tank[kBlue].x);
      EXPECT_EQ(s.flag[kRed].y, s.tank[kBlue].y);
    }
  }
}

TEST(TankRules, OwnFlagIsNeverPickedUpOrReturned) {
  Game g;
  g.s.flag[kBlue].x = 300.0;
  g.s.flag[kBlue].y = 700.0;
  pose(g.s.tank[kBlue], 300.0, 700.0, 0.0);
  g.apply();
  step_n(*g.d, kIdle, 5);
  const TankSnapshot s = g.now();
  EXPECT_EQ(s.tank[kBlue].carrying, 0);
  EXPECT_EQ(s.flag[kBlue].carrier, kNoCarrier);
  EXPECT_EQ(s.flag[kBlue].x, 300.0);
  EXPECT_EQ(s.flag[kBlue].y, 700.0);
}

TEST(TankRules, CaptureZoneIs85PxAroundTheOwnBaseAndPaysTheRewardScale) {
  for (double scale : {1.0, 100.0}) {
    for (double dist : {84.9, 85.1}) {
      TankOptions o = quiet_options();
      o.reward_scale = scale;
      Game g(o);
      pose(g.s.tank[kBlue], 60.0 + dist, 60.0, 90.0);
      g.s.tank[kBlue].carrying = 1;
      g.s.flag[kRed].carrier = kBlue;
      g.s.flag[kRed].x = 60.0 + dist;
      g.s.flag[kRed].y = 60.0;
      g.apply();
      const StepResult r = step1(*g.d, kIdle);
      const TankSnapshot s = g.now();
      if (dist < 85) {
        EXPECT_EQ(r.reward, scale);
        EXPECT_EQ(s.tank[kBlue].captures, 1);
        EXPECT_EQ(s.tank[kBlue].carrying, 0);
        EXPECT_EQ(s.flag[kRed].carrier, kNoCarrier);
        EXPECT_EQ(s.flag[kRed].x, 740.0);
        EXPECT_EQ(s.flag[kRed].y, 740.0);
        double info[10];
        g.d->episode_info(0, info);
        EXPECT_EQ(info[0], 1.0);
        EXPECT_EQ(info[4], 1.0);  // score
      } else {
        EXPECT_EQ(r.reward, 0.0f);
        EXPECT_EQ(s.tank[kBlue].carrying, 1);
      }
    }
  }
}

TEST(TankRules, RedCaptureIsNegativeRewardEvenWithTheOwnFlagAway) {
  TankOptions o;  // opponent on
  o.reward_scale = 100.0;
  Game g(o);
  pose(g.s.tank[kRed], 740.0, 700.0, 90.0);
  g.s.tank[kRed].carrying = 1;
  g.s.flag[kBlue].carrier = kRed;
  g.s.flag[kBlue].x = 740.0;
  g.s.flag[kBlue].y = 700.0;
  g.s.flag[kRed].x = 400.0;  // red's own flag is not at home: capture still counts
  g.s.flag[kRed].y = 400.0;
  g.apply();
  const StepResult r = step1(*g.d, kIdle);
  EXPECT_EQ(r.reward, -100.0f);
  const TankSnapshot s = g.now();
  EXPECT_EQ(s.tank[kRed].captures, 1);
  EXPECT_EQ(s.flag[kBlue].x, 60.0);
  EXPECT_EQ(s.flag[kBlue].carrier, kNoCarrier);
}

TEST(TankRules, PickupInsideTheOwnCaptureZoneScoresOneStepLater) {
  Game g;
  // A red flag dropped inside blue's capture zone.
  g.s.flag[kRed].x = 100.0;
  g.s.flag[kRed].y = 100.0;
  pose(g.s.tank[kBlue], 100.0, 110.0, 0.0);
  g.apply();
  EXPECT_EQ(step1(*g.d, kIdle).reward, 0.0f);
  EXPECT_EQ(g.now().tank[kBlue].carrying, 1);
  EXPECT_EQ(step1(*g.d, kIdle).reward, 1.0f);
}

// Puts one bullet of `owner` at (x, y) flying along `heading`.
void add_bullet(TankSnapshot& s, int owner, double x, double y, double heading) {
  auto& b = s.bullet[s.bullet_count++];
  b.x = b.prev_x = x;
  b.y = b.prev_y = y;
  b.dir_x = std::cos(heading * M_PI / 180.0);
  b.dir_y = std::sin(heading * M_PI / 180.0);
  b.owner = static_cast<uint8_t>(owner);
  b.term = 0;
}

TEST(TankRules, KilledCarrierDropsTheFlagWhereItStandsAndItStaysThere) {
  Game g;
  pose(g.s.tank[kRed], 400.0, 650.0, 0.0);
  g.s.tank[kRed].carrying = 1;
  g.s.flag[kBlue].carrier = kRed;
  g.s.flag[kBlue].x = 400.0;
  g.s.flag[kBlue].y = 650.0;
  add_bullet(g.s, kBlue, 400.0 - 37.0, 650.0, 0.0);
  g.apply();
  step1(*g.d, kIdle);
  TankSnapshot s = g.now();
  EXPECT_EQ(s.tank[kRed].dead, 1);
  EXPECT_EQ(s.tank[kRed].x, -50.0);
  EXPECT_EQ(s.tank[kRed].deaths, 1);
  EXPECT_EQ(s.tank[kRed].carrying, 0);
  EXPECT_EQ(s.bullet_count, 0);
  EXPECT_EQ(s.flag[kBlue].carrier, kNoCarrier);
  EXPECT_EQ(s.flag[kBlue].x, 400.0);
  EXPECT_EQ(s.flag[kBlue].y, 650.0);
  // No return: it lies there, even with its owner sitting on it.
  pose(s.tank[kBlue], 400.0, 660.0, 0.0);
  g.d->restore(0, s);
  step_n(*g.d, kIdle, 50);
  s = g.now();
  EXPECT_EQ(s.flag[kBlue].x, 400.0);
  EXPECT_EQ(s.flag[kBlue].carrier, kNoCarrier);
}

TEST(TankRules, BulletHitThresholdIs38Px) {
  for (double dist : {37.9, 38.1}) {
    Game g;
    pose(g.s.tank[kRed], 400.0, 650.0, 0.0);
    add_bullet(g.s, kBlue, 400.0, 650.0 - dist, 180.0);  // flying sideways past red
    g.apply();
    step1(*g.d, kIdle);
    EXPECT_EQ(g.now().tank[kRed].dead, dist < 38) << dist;
  }
}

TEST(TankRules, ShotsComeEvery99StepsAndTheReloadCounterWraps) {
  Game g;
  g.apply();
  std::vector<int> shot_steps;
  int last_shots = 0;
  for (int t = 1; t <= 300; ++t) {
    step1(*g.d, kFire);
    const TankSnapshot s = g.now();
    if (s.tank[kBlue].shots != last_shots) {
      shot_steps.push_back(t);
      last_shots = s.tank[kBlue].shots;
      EXPECT_EQ(s.tank[kBlue].reload, 2);
    }
    if (!shot_steps.empty() && t == shot_steps.back() + 97) {
      EXPECT_EQ(s.tank[kBlue].reload, 99);
    }
    if (!shot_steps.empty() && t == shot_steps.back() + 98) {
      EXPECT_EQ(s.tank[kBlue].reload, 0);
    }
  }
  EXPECT_EQ(shot_steps, (std::vector<int>{1, 100, 199, 298}));
}

TEST(TankRules, FireNeedsTriggerAboveZero) {
  for (float trigger : {0.0f, 1e-3f}) {
    Game g;
    g.apply();
    step1(*g.d, {-1.0f, 0.0f, trigger});
    EXPECT_EQ(g.now().tank[kBlue].shots, trigger > 0 ? 1 : 0) << trigger;
  }
}

TEST(TankRules, BulletSpawnsAheadOfThePreMovePositionAndFlies10PxPerStep) {
  Game g;
  pose(g.s.tank[kBlue], 150.0, 650.0, 30.0);
  g.apply();
  const double cx = std::cos(30.0 * M_PI / 180.0), cy = std::sin(30.0 * M_PI / 180.0);
  step1(*g.d, {1.0f, 0.0f, 1.0f});  // full speed and fire: the bullet starts from the old centre
  TankSnapshot s = g.now();
  ASSERT_EQ(s.bullet_count, 1);
  EXPECT_NEAR(s.bullet[0].x, 150.0 + cx * (53.3006 + 10.0), 1e-3);
  EXPECT_NEAR(s.bullet[0].y, 650.0 + cy * (53.3006 + 10.0), 1e-3);
  EXPECT_NEAR(s.tank[kBlue].x, 150.0 + 4 * cx, 1e-12);
  step1(*g.d, kIdle);
  s = g.now();
  EXPECT_NEAR(s.bullet[0].x, 150.0 + cx * (53.3006 + 20.0), 1e-3);
  // A bullet never hits its shooter, even when the shooter drives into it.
  EXPECT_EQ(s.tank[kBlue].dead, 0);
}

TEST(TankRules, BulletLeavingTheArenaGetsOneMoreTouchTestOutside) {
  Game g;
  pose(g.s.tank[kRed], 845.0, 400.0, 0.0);  // a tank outside the right wall (test-only state)
  add_bullet(g.s, kBlue, 795.0, 400.0, 0.0);
  g.apply();
  step1(*g.d, kIdle);  // tested at 795 (50 px away), moves to 805
  TankSnapshot s = g.now();
  ASSERT_EQ(s.bullet_count, 1);
  EXPECT_EQ(s.bullet[0].term, 0);
  EXPECT_NEAR(s.bullet[0].x, 805.0, 1e-9);
  step1(*g.d, kIdle);  // tested at 805 (40 px), outside: marked, moves to 815
  s = g.now();
  ASSERT_EQ(s.bullet_count, 1);
  EXPECT_EQ(s.bullet[0].term, 1);
  EXPECT_EQ(s.tank[kRed].dead, 0);
  step1(*g.d, kIdle);  // last touch test at 815 (30 px): hits, then removed
  s = g.now();
  EXPECT_EQ(s.bullet_count, 0);
  EXPECT_EQ(s.tank[kRed].dead, 1);
}

TEST(TankRules, MarkedBulletIsRemovedAfterItsLastTestEvenWithoutAHit) {
  Game g;
  add_bullet(g.s, kBlue, 805.0, 400.0, 0.0);
  g.apply();
  step1(*g.d, kIdle);
  EXPECT_EQ(g.now().bullet_count, 1);
  step1(*g.d, kIdle);
  EXPECT_EQ(g.now().bullet_count, 0);
}

TEST(TankRules, ObstacleStopsBullets) {
  Game g;
  add_bullet(g.s, kRed, 300.0 - 37.0, 300.0, 0.0);
  g.apply();
  step1(*g.d, kIdle);
  EXPECT_EQ(g.now().bullet_count, 0);
}

TEST(TankRules, NextBulletIsSkippedAfterARemovalWhenStrict) {
  for (bool strict : {true, false}) {
    TankOptions o = quiet_options();
    o.strict_quirks = strict;
    Game g(o);
    add_bullet(g.s, kRed, 300.0 - 37.0, 300.0, 0.0);  // removed this step (obstacle 1)
    add_bullet(g.s, kRed, 100.0, 400.0, 90.0);        // the next object in the list
    g.apply();
    step1(*g.d, kIdle);
    const TankSnapshot s = g.now();
    ASSERT_EQ(s.bullet_count, 1);
    EXPECT_NEAR(s.bullet[0].y, strict ? 400.0 : 410.0, 1e-9) << strict;
  }
}

TEST(TankRules, RespawnDelayFollowsThePerStepHazard) {
  const int n = 3000;
  auto d = make_tank(n);
  for (int i = 0; i < n; ++i) {
    d->reset(i, 1000 + i, nullptr);
    TankSnapshot s = d->snapshot(i);
    pose(s.tank[kBlue], -50.0, -50.0, 0.0);
    s.tank[kBlue].dead = 1;
    s.tank[kBlue].death_step = 0;
    d->restore(i, s);
  }
  std::vector<float> act(3 * n), obs(n * 136), rew(n);
  for (int i = 0; i < n; ++i) act[3 * i] = -1.0f, act[3 * i + 2] = -1.0f;
  std::vector<uint8_t> term(n), trunc(n);
  std::vector<int> delay(n, 0);
  for (int t = 1; t <= 202; ++t) {
    d->step(0, n, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
    for (int i = 0; i < n; ++i) {
      if (!delay[i] && !d->snapshot(i).tank[kBlue].dead) delay[i] = t;
    }
  }
  // Exact distribution: P(k | not yet) = (k - 100) / 101 for k = 101..201.
  double mean = 0, survive = 1;
  for (int k = 101; k <= 201; ++k) {
    const double p = survive * (k - 100) / 101.0;
    mean += k * p;
    survive -= p;
  }
  EXPECT_NEAR(mean, 112.3, 0.05);
  double sum = 0;
  int lo = 1000, hi = 0;
  for (int v : delay) {
    ASSERT_GT(v, 0);
    sum += v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_NEAR(sum / n, mean, 0.4);  // standard error 6.3 / sqrt(3000) = 0.12
  EXPECT_GE(lo, 101);
  EXPECT_LE(lo, 104);
  EXPECT_LE(hi, 201);
  EXPECT_GE(hi, 125);
}

TEST(TankRules, RespawnedTankIsAGhostForSixUpdatesAndBulletsPassThrough) {
  Game g;
  pose(g.s.tank[kBlue], -50.0, -50.0, 0.0);
  g.s.tank[kBlue].dead = 1;
  g.s.tank[kBlue].death_step = -1000;  // respawns on the first dead step
  g.apply();
  step1(*g.d, kIdle);
  TankSnapshot s = g.now();
  ASSERT_EQ(s.tank[kBlue].dead, 0);
  EXPECT_EQ(s.tank[kBlue].x, 0.0);
  EXPECT_EQ(s.tank[kBlue].y, 50.0);
  EXPECT_EQ(s.tank[kBlue].ghost, 1);
  for (int update = 1; update <= 7; ++update) {
    // A red bullet right next to blue every step: it passes through while blue is a ghost.
    s = g.now();
    const bool ghost_before = s.tank[kBlue].ghost;
    s.bullet_count = 0;
    add_bullet(s, kRed, s.tank[kBlue].x + 20.0, s.tank[kBlue].y + 20.0, 90.0);
    g.d->restore(0, s);
    step1(*g.d, kIdle);
    s = g.now();
    if (update <= 6) {
      EXPECT_EQ(s.tank[kBlue].ghost, 1) << update;
      EXPECT_EQ(s.tank[kBlue].dead, 0) << update;
    } else {
      EXPECT_EQ(s.tank[kBlue].ghost, 0) << update;  // cleared during the 7th update
      EXPECT_TRUE(ghost_before);
      EXPECT_EQ(s.tank[kBlue].dead, 1);  // the bullet is tested after the update
    }
  }
}

TEST(TankRules, StaleSidesBlockUpAndLeftOnTheFirstUpdateAfterRespawn) {
  for (bool strict : {true, false}) {
    TankOptions o = quiet_options();
    o.strict_quirks = strict;
    Game g(o);
    pose(g.s.tank[kBlue], -50.0, -50.0, 300.0);  // heading up and to the right
    g.s.tank[kBlue].dead = 1;
    g.s.tank[kBlue].death_step = -1000;
    g.apply();
    step1(*g.d, kAhead);  // respawn step, no update
    step1(*g.d, kAhead);  // first update
    const TankSnapshot s = g.now();
    const double dx = 4 * std::cos(300.0 * M_PI / 180.0), dy = 4 * std::sin(300.0 * M_PI / 180.0);
    EXPECT_NEAR(s.tank[kBlue].x, dx, 1e-9);
    EXPECT_NEAR(s.tank[kBlue].y, strict ? 50.0 : 50.0 + dy, 1e-9) << strict;
  }
}

TEST(TankRules, WallsConfineTheCentreWithOneStepOfOvershoot) {
  for (double heading : {0.0, 90.0, 180.0, 270.0}) {
    Game g;
    pose(g.s.tank[kBlue], 400.0, 700.0, heading);
    pose(g.s.tank[kRed], 700.0, 150.0, 0.0);
    g.apply();
    step_n(*g.d, kAhead, 300);
    const TankSnapshot s = g.now();
    const double x = s.tank[kBlue].x, y = s.tank[kBlue].y;
    if (heading == 0.0) {
      EXPECT_TRUE(x >= 775.0 && x < 779.0) << x;
    }
    if (heading == 180.0) {
      EXPECT_TRUE(x <= 25.0 && x > 21.0) << x;
    }
    if (heading == 90.0) {
      EXPECT_TRUE(y >= 775.0 && y < 779.0) << y;
    }
    if (heading == 270.0) {
      EXPECT_TRUE(y <= 25.0 && y > 21.0) << y;
    }
  }
}

TEST(TankRules, ObstacleBlocksTheFacingComponentAndTheTankSlides) {
  Game g;
  pose(g.s.tank[kBlue], 200.0, 300.0, 0.0);  // heading straight at obstacle 1 (300, 300)
  g.apply();
  step_n(*g.d, kAhead, 40);
  TankSnapshot s = g.now();
  EXPECT_GT(s.tank[kBlue].x, 240.0);  // stops 10 px short of the faces: 60 between centres
  EXPECT_LE(s.tank[kBlue].x, 244.0);
  EXPECT_EQ(s.tank[kBlue].y, 300.0);
  // Diagonal approach: x is clipped, y keeps going, so the tank slides along the face.
  Game h;
  pose(h.s.tank[kBlue], 245.0, 300.0, 20.0);  // already touching, obstacle to the right
  h.apply();
  step_n(*h.d, kAhead, 2);
  s = h.now();
  EXPECT_EQ(s.tank[kBlue].x, 245.0);
  EXPECT_NEAR(s.tank[kBlue].y - 300.0, 8 * std::sin(20.0 * M_PI / 180.0), 1e-9);
}

TEST(TankRules, TanksBlockEachOtherUnlessOneIsAGhost) {
  for (bool ghost : {false, true}) {
    Game g;
    // Ghost case: start already touching, so the ghost's 6 updates suffice to show the overlap.
    pose(g.s.tank[kBlue], ghost ? 345.0 : 300.0, 700.0, 0.0);
    pose(g.s.tank[kRed], 400.0, 700.0, 0.0);
    g.s.tank[kRed].ghost = ghost;
    g.apply();
    step_n(*g.d, kAhead, ghost ? 3 : 12);
    const double gap = g.now().tank[kRed].x - g.now().tank[kBlue].x;
    if (ghost) {
      EXPECT_LT(gap, 56.0);
    } else {
      EXPECT_GE(gap, 56.0);
      EXPECT_LT(gap, 60.0);
    }
  }
}

TEST(TankRules, SectorsOfTheBlockingRule) {
  // The other tank straight above, right, below and left (screen y down).
  const std::map<int, std::pair<double, double>> offsets = {{kBlockUp, {0.0, -55.0}},
                                                            {kBlockRight, {55.0, 0.0}},
                                                            {kBlockDown, {0.0, 55.0}},
                                                            {kBlockLeft, {-55.0, 0.0}}};
  for (const auto& [bit, off] : offsets) {
    Game g;
    pose(g.s.tank[kBlue], 400.0, 400.0, 0.0);
    pose(g.s.tank[kRed], 400.0 + off.first, 400.0 + off.second, 0.0);
    g.apply();
    // Blue drives in the blocked direction and must not move along that axis.
    const double heading = bit == kBlockUp      ? 270.0
                           : bit == kBlockRight ? 0.0
                           : bit == kBlockDown  ? 90.0
                                                : 180.0;
    TankSnapshot s = g.now();
    pose(s.tank[kBlue], 400.0, 400.0, heading);
    g.d->restore(0, s);
    step1(*g.d, kAhead);
    s = g.now();
    EXPECT_NEAR(s.tank[kBlue].x, 400.0, 1e-9) << bit;
    EXPECT_NEAR(s.tank[kBlue].y, 400.0, 1e-9) << bit;
  }
}

TEST(TankRules, TruncatedOnTheLastStepNeverTerminated) {
  TankOptions o = quiet_options();
  o.episode_steps = 50;
  auto d = make_tank(1, o);
  d->reset(0, 2, nullptr);
  for (int t = 1; t <= 50; ++t) {
    const StepResult r = step1(*d, kAhead);
    EXPECT_EQ(r.terminated, 0);
    EXPECT_EQ(r.truncated, t == 50 ? 1 : 0);
  }
  d->set_param(0, "episode_steps", 60);
  d->reset(0, 2, nullptr);
  EXPECT_EQ(step_n(*d, kIdle, 60).truncated, 1);
}

// Snapshots with counters no game reaches are refused before anything is applied (a reload
// counter of -2147483616 overflowed the observation; tests/fuzz/corpus/env_state/regress-*).
TEST(TankRules, SnapshotCountersOutsideTheirCyclesAreRefused) {
  Game g;
  g.apply();
  const TankSnapshot good = g.now();
  auto refused = [&](auto change, const char* name) {
    TankSnapshot bad = good;
    change(bad);
    try {
      g.d->restore(0, bad);
      ADD_FAILURE() << name << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
    const TankSnapshot after = g.now();
    EXPECT_EQ(std::memcmp(&after, &good, sizeof good), 0)
        << name << ": the refused state changed the game";
  };
  refused([](TankSnapshot& s) { s.tank[kBlue].reload = -2147483616; }, "reload");
  refused([](TankSnapshot& s) { s.tank[kRed].reload = kReloadSteps; }, "reload");
  refused([](TankSnapshot& s) { s.tank[kBlue].ghost_counter = -1; }, "ghost_counter");
  refused([](TankSnapshot& s) { s.tank[kRed].ghost_counter = kGhostCount + 2; }, "ghost_counter");
  refused([&](TankSnapshot& s) { s.tank[kBlue].death_step = good.t + 1; }, "death_step");
  refused([](TankSnapshot& s) { s.t = s.episode_steps + 1; }, "t out of range");
  // Every value the rules reach is kept.
  TankSnapshot edge = good;
  edge.tank[kBlue].reload = kReloadSteps - 1;
  edge.tank[kRed].ghost_counter = kGhostCount + 1;
  EXPECT_NO_THROW(g.d->restore(0, edge));
}

}  // namespace
}  // namespace tp::tank
