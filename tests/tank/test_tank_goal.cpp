// The tank's goal access for hindsight relabelling (flag_goal): observation layout, goals, their
// reward against the game's own flag pickups, snapshots and determinism.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <thread>

#include "core/rng.h"
#include "engine/registry.h"
#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

using namespace testing;

TankOptions goal_options(bool on) {
  TankOptions o;
  o.flag_goal = on;
  return o;
}

// One instance driven by the demonstrator, with a random action on a share of the steps so the
// games differ from a pure script (the stream is fixed, so the run is too).
struct Game {
  TankDomain d;
  std::vector<float> obs;
  float reward = 0;
  uint8_t term = 0, trunc = 0;
  Rng rng;
  Game(const TankOptions& o, uint64_t seed, double random_share = 0.2)
      : d(1, o), obs(d.spec().observation.dim()), rng(Rng::stream(5, seed)), share(random_share) {
    d.reset(0, seed, obs.data());
  }
  void step() {
    std::array<float, 3> a;
    d.demonstrate(0, 1, a.data());
    if (rng.uniform() < share) {
      for (float& v : a) v = static_cast<float>(rng.uniform(-1.0, 1.0));
    }
    d.step(0, 1, a.data(), obs.data(), &reward, &term, &trunc);
  }
  double share;
};

TEST(TankGoal, OffLeavesTheObservationAndTheGameUnchanged) {
  auto plain = make_domain("tank", 1, Config{});
  Config off;
  off.set("flag_goal", false);
  auto keyed = make_domain("tank", 1, off);
  ASSERT_EQ(keyed->spec().goal_dim, 0);
  ASSERT_EQ(keyed->spec().observation.dim(), 136);
  EXPECT_EQ(keyed->spec().observation.low, plain->spec().observation.low);
  EXPECT_EQ(keyed->spec().observation.high, plain->spec().observation.high);
  std::vector<float> a(136), b(136);
  plain->reset(0, 11, a.data());
  keyed->reset(0, 11, b.data());
  for (int t = 0; t < 600; ++t) {
    ASSERT_EQ(std::memcmp(a.data(), b.data(), sizeof(float) * a.size()), 0) << "step " << t;
    float act[3], ra, rb;
    uint8_t ta, tb, ua, ub;
    plain->demonstrate(0, 1, act);
    plain->step(0, 1, act, a.data(), &ra, &ta, &ua);
    keyed->demonstrate(0, 1, act);
    keyed->step(0, 1, act, b.data(), &rb, &tb, &ub);
    ASSERT_EQ(ra, rb);
  }
  EXPECT_EQ(plain->get_state(0), keyed->get_state(0));
}

TEST(TankGoal, OnAppendsTheRedFlagHomeAndAchievesBluesPosition) {
  Game off(goal_options(false), 3), on(goal_options(true), 3);
  const DomainSpec& s = on.d.spec();
  ASSERT_EQ(s.goal_dim, 2);
  ASSERT_EQ(s.observation.dim(), 138);
  ASSERT_EQ(s.observation.low.size(), 138u);
  const TankModel& m = on.d.model();
  const float home[2] = {static_cast<float>(m.flag_home[kRed].centre.x / m.arena_w),
                         static_cast<float>(m.flag_home[kRed].centre.y / m.arena_h)};
  EXPECT_FLOAT_EQ(home[0], 740.0f / 800.0f);  // the blocks map's red flag at (740, 740)
  EXPECT_FLOAT_EQ(home[1], 740.0f / 800.0f);
  EXPECT_FLOAT_EQ(s.observation.low[136], -50.0f / 800.0f);  // a dead blue's parking spot
  EXPECT_EQ(s.observation.high[137], 1.0f);
  for (int k = 0; k < 136; ++k) {
    EXPECT_EQ(s.observation.low[k], off.d.spec().observation.low[k]);
    EXPECT_EQ(s.observation.high[k], off.d.spec().observation.high[k]);
  }
  bool saw_dead = false;
  for (int t = 0; t <= 3000; ++t) {
    ASSERT_EQ(std::memcmp(on.obs.data(), off.obs.data(), sizeof(float) * 136), 0) << t;
    ASSERT_EQ(on.obs[136], home[0]) << t;
    ASSERT_EQ(on.obs[137], home[1]) << t;
    float desired[2], achieved[2];
    on.d.desired_goal(0, desired);
    on.d.achieved_goal(0, achieved);
    ASSERT_EQ(desired[0], home[0]);
    ASSERT_EQ(desired[1], home[1]);
    const TankSnapshot snap = on.d.snapshot(0);
    ASSERT_EQ(achieved[0], static_cast<float>(snap.tank[kBlue].x / 800.0)) << t;
    ASSERT_EQ(achieved[1], static_cast<float>(snap.tank[kBlue].y / 800.0)) << t;
    for (int k = 0; k < 2; ++k) {
      ASSERT_GE(achieved[k], s.observation.low[136 + k]);
      ASSERT_LE(achieved[k], s.observation.high[136 + k]);
    }
    saw_dead |= snap.tank[kBlue].dead != 0;
    ASSERT_EQ(on.reward, off.reward);
    on.step();
    off.step();
  }
  EXPECT_TRUE(saw_dead) << "the run should include a death of blue";
  // The observation the domain reports equals the one the last step wrote.
  std::vector<float> now(138);
  on.d.observation(0, now.data());
  EXPECT_EQ(now, on.obs);
}

// The reward of step t's achieved goal is 1 exactly when step t + 1's touch test finds blue on
// the red flag at its home; while that flag is free there, this is the game's own pickup.
TEST(TankGoal, RewardIsOneExactlyWhenTheGamePicksUpTheFlagAtHome) {
  // Red idle (one game), and red playing (four games: blue reaches the flag less often then).
  for (bool opponent : {false, true}) {
    TankOptions o = goal_options(true);
    o.opponent = opponent;
    const int kSteps = 20000;
    int pickups = 0, rewarded = 0, carried_home = 0;
    for (uint64_t seed = 21; seed < (opponent ? 25u : 22u); ++seed) {
      Game r(o, seed);
      const TankModel& m = r.d.model();
      for (int t = 0; t < kSteps; ++t) {
        float achieved[2], desired[2], reward;
        r.d.achieved_goal(0, achieved);
        r.d.desired_goal(0, desired);
        r.d.goal_reward(1, achieved, desired, &reward);
        ASSERT_TRUE(reward == 0.0f || reward == 1.0f);
        const TankSnapshot before = r.d.snapshot(0);
        const bool free_at_home = before.flag[kRed].carrier == kNoCarrier &&
                                  before.flag[kRed].x == m.flag_home[kRed].centre.x &&
                                  before.flag[kRed].y == m.flag_home[kRed].centre.y;
        r.step();
        const bool picked = r.d.snapshot(0).tank[kBlue].pickups > before.tank[kBlue].pickups;
        if (free_at_home) {
          ASSERT_EQ(picked, reward == 1.0f)
              << "opponent " << opponent << " seed " << seed << " step " << t;
        } else if (reward == 1.0f) {
          ++carried_home;  // blue still on the flag's home with the flag in tow
        }
        pickups += picked;
        rewarded += reward == 1.0f;
      }
    }
    std::printf("opponent %d: %d pickups, %d rewarded steps, %d of them carrying\n", opponent,
                pickups, rewarded, carried_home);
    EXPECT_GE(pickups, 5) << "opponent " << opponent;
    EXPECT_GT(carried_home, 0) << "opponent " << opponent;
    EXPECT_LT(rewarded, kSteps / 10) << "opponent " << opponent;
  }
}

TEST(TankGoal, RewardFollowsThePickupReachAndTheArenaScale) {
  TankDomain d(2, goal_options(true));
  const double reach = d.flag_reach();
  EXPECT_DOUBLE_EQ(reach, 47.5);  // 50 / 2 + 25 / 2 + 10
  const float g[2] = {740.0f / 800.0f, 740.0f / 800.0f};
  // Pairs: (achieved, desired) rows; inside and outside the reach along each axis, far away, and
  // a relabelled goal met exactly.
  const float achieved[] = {
      (740.0f - 47.0f) / 800.0f, g[1], g[0], (740.0f + 48.0f) / 800.0f, 0.1f, 0.9f, 0.3f, 0.4f};
  const float desired[] = {g[0], g[1], g[0], g[1], g[0], g[1], 0.3f, 0.4f};
  float r[4];
  d.goal_reward(4, achieved, desired, r);
  EXPECT_EQ(r[0], 1.0f);
  EXPECT_EQ(r[1], 0.0f);
  EXPECT_EQ(r[2], 0.0f);
  EXPECT_EQ(r[3], 1.0f);
}

TEST(TankGoal, SnapshotsCarryNoGoalAndRestoreTheObservation) {
  Game r(goal_options(true), 8);
  for (int t = 0; t < 900; ++t) r.step();
  const std::vector<uint8_t> saved = r.d.get_state(0);
  const std::vector<float> obs_saved = r.obs;
  for (int t = 0; t < 300; ++t) r.step();
  r.d.set_state(0, saved);
  std::vector<float> now(138);
  r.d.observation(0, now.data());
  EXPECT_EQ(now, obs_saved);
  // The game state is the same with or without goals, so a plain domain's snapshot restores too.
  TankDomain plain(1, goal_options(false));
  plain.set_state(0, saved);
  EXPECT_EQ(plain.get_state(0), saved);
  std::vector<float> plain_obs(136);
  plain.observation(0, plain_obs.data());
  EXPECT_EQ(std::memcmp(plain_obs.data(), obs_saved.data(), sizeof(float) * 136), 0);
}

TEST(TankGoal, ThreadSplitDoesNotChangeTheGames) {
  const int n = 8;
  TankDomain one(n, goal_options(true)), two(n, goal_options(true));
  const int dim = one.spec().observation.dim();
  std::vector<float> o1(size_t(n) * dim), o2(o1.size()), act(3 * n), r1(n), r2(n);
  std::vector<uint8_t> t1(n), t2(n), u1(n), u2(n);
  for (int i = 0; i < n; ++i) {
    one.reset(i, 100 + i, o1.data());
    two.reset(i, 100 + i, o2.data());
  }
  std::vector<float> a1(2 * n), a2(2 * n);
  for (int t = 0; t < 1500; ++t) {
    one.demonstrate(0, n, act.data());
    one.step(0, n, act.data(), o1.data(), r1.data(), t1.data(), u1.data());
    two.demonstrate(0, n, act.data());
    std::thread left(
        [&] { two.step(0, n / 2, act.data(), o2.data(), r2.data(), t2.data(), u2.data()); });
    std::thread right(
        [&] { two.step(n / 2, n, act.data(), o2.data(), r2.data(), t2.data(), u2.data()); });
    left.join();
    right.join();
    ASSERT_EQ(o1, o2) << t;
    ASSERT_EQ(r1, r2) << t;
    for (int i = 0; i < n; ++i) {
      one.achieved_goal(i, &a1[2 * i]);
      two.achieved_goal(i, &a2[2 * i]);
    }
    ASSERT_EQ(a1, a2) << t;
  }
}

TEST(TankGoal, RefusedWhereThePickupDependsOnTheHeading) {
  Config c;
  c.set("flag_goal", true);
  c.set("collision_mode", std::string("box2d_true_shapes"));
  try {
    make_domain("tank", 1, c);
    FAIL() << "flag_goal with box2d_true_shapes was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("flag_goal"), std::string::npos) << e.what();
  }
  c.set("collision_mode", std::string("box2d_circles"));
  EXPECT_EQ(make_domain("tank", 1, c)->spec().goal_dim, 2);
}

}  // namespace
}  // namespace tp::tank
