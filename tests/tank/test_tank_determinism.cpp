// Tank determinism (batch size, range splits, threads), snapshots, bad actions and collision-mode
// agreement.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "core/rng.h"
#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

using namespace testing;

// Actions for instance i at step t: the demonstrator most of the time, random otherwise, from
// the instance's own stream (so they do not depend on N either).
struct Driver {
  TankDomain& d;
  int n;
  std::vector<float> act, obs, rew;
  std::vector<uint8_t> term, trunc;
  std::vector<Rng> rng;
  Driver(TankDomain& dom, const std::vector<uint64_t>& stream_ids)
      : d(dom),
        n(dom.size()),
        act(3 * n),
        obs(static_cast<size_t>(n) * dom.spec().observation.dim()),
        rew(n),
        term(n),
        trunc(n) {
    for (int i = 0; i < n; ++i) {
      rng.push_back(Rng::stream(99, stream_ids[i]));
      d.reset(i, derive_seed(7, stream_ids[i]), obs.data());
    }
  }
  void choose() {
    d.demonstrate(0, n, act.data());
    for (int i = 0; i < n; ++i) {
      if (rng[i].uniform() < 0.3) {
        for (int k = 0; k < 3; ++k) act[3 * i + k] = static_cast<float>(rng[i].uniform(-1.2, 1.2));
      }
    }
  }
  // Steps [0, n) split into `parts` ranges, each on its own thread.
  void step(int parts) {
    choose();
    std::vector<std::thread> threads;
    for (int p = 0; p < parts; ++p) {
      const int b = n * p / parts, e = n * (p + 1) / parts;
      threads.emplace_back([this, b, e] {
        d.step(b, e, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
      });
    }
    for (auto& t : threads) t.join();
  }
};

TEST(TankDeterminism, InstanceOfABatchEqualsAStandaloneInstanceForAnyThreadCount) {
  const int n = 64, steps = 1500;
  std::vector<uint64_t> ids(n);
  for (int i = 0; i < n; ++i) ids[i] = i;
  TankOptions o;
  TankDomain big1(n, o), big2(n, o), big4(n, o);
  Driver d1(big1, ids), d2(big2, ids), d4(big4, ids);
  const int probe = 37;
  TankDomain single(1, o);
  Driver ds(single, {static_cast<uint64_t>(probe)});
  const int dim = big1.spec().observation.dim();
  for (int t = 0; t < steps; ++t) {
    d1.step(1);
    d2.step(2);
    d4.step(4);
    ds.step(1);
    ASSERT_EQ(d1.obs, d2.obs) << "step " << t;
    ASSERT_EQ(d1.obs, d4.obs) << "step " << t;
    ASSERT_EQ(d1.rew, d4.rew);
    for (int k = 0; k < dim; ++k) ASSERT_EQ(ds.obs[k], d1.obs[probe * dim + k]) << t << " " << k;
    ASSERT_EQ(ds.rew[0], d1.rew[probe]);
  }
  double a[10], b[10];
  big1.episode_info(probe, a);
  single.episode_info(0, b);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(a[k], b[k]);
}

TEST(TankDeterminism, SetStateOfGetStateReplaysExactly) {
  TankDomain d(1, TankOptions{});
  Driver dr(d, {3});
  for (int t = 0; t < 700; ++t) dr.step(1);
  const std::vector<uint8_t> saved = d.get_state(0);
  const std::vector<float> obs_saved = dr.obs;
  EXPECT_EQ(d.get_state(0), saved);
  d.set_state(0, saved);
  EXPECT_EQ(d.get_state(0), saved);  // exact no-op
  const std::vector<Rng> rng_saved = dr.rng;
  std::vector<std::vector<float>> first;
  for (int t = 0; t < 400; ++t) {
    dr.step(1);
    first.push_back(dr.obs);
  }
  d.set_state(0, saved);
  dr.rng = rng_saved;
  // The restored instance observes what it observed when the state was taken.
  std::vector<float> now(d.spec().observation.dim());
  d.observation(0, now.data());
  EXPECT_EQ(now, obs_saved);
  EXPECT_NE(now, first.back()) << "the observation did change after the save";
  for (int t = 0; t < 400; ++t) {
    dr.step(1);
    ASSERT_EQ(dr.obs, first[t]) << t;
  }
  // Copying a state into another instance of a batch reproduces it there.
  TankDomain other(3, TankOptions{});
  other.set_state(2, d.get_state(0));
  EXPECT_EQ(other.get_state(2), d.get_state(0));
}

TEST(TankDeterminism, SetStateRejectsForeignBytes) {
  TankDomain d(1, TankOptions{});
  std::vector<uint8_t> bad = d.get_state(0);
  bad.pop_back();
  EXPECT_THROW(d.set_state(0, bad), std::invalid_argument);
  TankOptions v;
  v.obs_blue_velocity = true;
  TankDomain wide(1, v);
  EXPECT_THROW(d.set_state(0, wide.get_state(0)), std::invalid_argument);
}

TEST(TankBadInput, NonFiniteAndOutOfRangeActionsFollowTheClampRule) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  TankDomain a(1, TankOptions{}), b(1, TankOptions{});
  a.reset(0, 4, nullptr);
  b.reset(0, 4, nullptr);
  std::vector<float> oa(136), ob(136);
  float ra, rb;
  uint8_t ta, tb, ua, ub;
  Rng rng(5);
  for (int t = 0; t < 3000; ++t) {
    float bad[3], good[3];
    for (int k = 0; k < 3; ++k) {
      const double u = rng.uniform();
      if (u < 0.2) {
        bad[k] = nan, good[k] = 0.0f;
      } else if (u < 0.35) {
        bad[k] = inf, good[k] = 1.0f;
      } else if (u < 0.5) {
        bad[k] = -inf, good[k] = -1.0f;
      } else if (u < 0.7) {
        bad[k] = static_cast<float>(rng.uniform(1.0, 1e30)), good[k] = 1.0f;
      } else {
        bad[k] = good[k] = static_cast<float>(rng.uniform(-1.0, 1.0));
      }
    }
    a.step(0, 1, bad, oa.data(), &ra, &ta, &ua);
    b.step(0, 1, good, ob.data(), &rb, &tb, &ub);
    ASSERT_EQ(oa, ob) << t;
    ASSERT_EQ(ra, rb);
    for (float v : oa) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_EQ(a.get_state(0), b.get_state(0));
}

TEST(TankCollisionModes, Box2dCirclesPlaysTheSameGameAsTheClosedForm) {
  TankOptions c, b;
  b.collision_mode = CollisionMode::kBox2dCircles;
  TankDomain dc(8, c), db(8, b);
  std::vector<uint64_t> ids = {0, 1, 2, 3, 4, 5, 6, 7};
  Driver rc(dc, ids), rb(db, ids);
  for (int t = 0; t < 3000; ++t) {
    rc.step(1);
    rb.step(1);
    ASSERT_EQ(rc.obs, rb.obs) << t;
  }
  EXPECT_GT(db.geometry().narrow_queries(), 0u);
  EXPECT_EQ(dc.geometry().narrow_queries(), 0u);
}

TEST(TankCollisionModes, TrueShapesTouchAtTheSquaresAndSweepBullets) {
  TankOptions o = quiet_options();
  o.collision_mode = CollisionMode::kBox2dTrueShapes;
  TankDomain d(1, o);
  d.reset(0, 1, nullptr);
  TankSnapshot s = d.snapshot(0);
  pose(s.tank[kBlue], 200.0, 300.0, 0.0);  // drive face-on into obstacle 1
  pose(s.tank[kRed], 650.0, 150.0, 0.0);
  d.restore(0, s);
  step_n(d, kAhead, 40);
  s = d.snapshot(0);
  EXPECT_GT(s.tank[kBlue].x, 250.0);  // squares touch at 50 between centres, not 60
  EXPECT_LE(s.tank[kBlue].x, 254.0);
  // A bullet whose last step jumped across a tank's corner is still caught by the sweep.
  TankGeometry g(CollisionMode::kBox2dTrueShapes);
  EXPECT_TRUE(g.bullet_touches(370.0, 430.0, 430.0, 370.0, 400.0, 400.0, 50.0, 0.0));
  EXPECT_FALSE(g.bullet_touches(370.0, 500.0, 430.0, 500.0, 400.0, 400.0, 50.0, 0.0));
  // The rotated box reaches further along its diagonal.
  EXPECT_FALSE(g.tank_touches_square(400.0, 400.0, 0.0, 400.0 + 37.0, 400.0 - 37.0, 20.0));
  EXPECT_TRUE(g.tank_touches_square(400.0, 400.0, 45.0, 400.0 + 37.0, 400.0, 20.0));
  EXPECT_FALSE(g.tank_touches_square(400.0, 400.0, 0.0, 400.0 + 37.0, 400.0, 20.0));
}

TEST(TankCollisionModes, TrueShapesGameRunsWithBothSidesScoring) {
  TankOptions o;
  o.collision_mode = CollisionMode::kBox2dTrueShapes;
  TankDomain d(4, o);
  Driver dr(d, {0, 1, 2, 3});
  // episode_info counts within the current episode, so the highest count any instance reached
  // is kept per statistic: blue_captures, red_captures, blue_deaths, red_deaths.
  double most[4] = {0, 0, 0, 0}, info[10];
  for (int t = 0; t < 6000; ++t) {
    dr.step(1);
    for (int i = 0; i < 4; ++i) {
      d.episode_info(i, info);
      for (int k = 0; k < 4; ++k) most[k] = std::max(most[k], info[k]);
    }
  }
  // Both sides score: each captures the flag and each destroys the other's tank.
  EXPECT_GT(most[0], 0) << "blue captures";
  EXPECT_GT(most[1], 0) << "red captures";
  EXPECT_GT(most[3], 0) << "blue kills (red deaths)";
  EXPECT_GT(most[2], 0) << "red kills (blue deaths)";
}

}  // namespace
}  // namespace tp::tank
