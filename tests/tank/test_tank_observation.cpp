// Tank observation: the worked example of spec §10.3 entry by entry, hand-computed features,
// stacking.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

using namespace testing;

TEST(TankObservation, WorkedExampleOfSpec) {
  auto d = make_tank();
  TankSnapshot s = d->snapshot(0);
  pose(s.tank[kBlue], 2.0, 50.0 + 4.0 * std::sin(60.0 * M_PI / 180.0), 60.0);
  pose(s.tank[kRed], 800.0, 750.0, 253.0);
  s.tank[kBlue].reload = s.tank[kRed].reload = 0;
  d->restore(0, s);
  float f[34];
  d->compute_frame(0, f);
  const float expected[34] = {0.0000f, 0.0000f, 1.0000f, 0.9388f, 0.8195f, 0.5886f, 0.5525f,
                              0.0000f, 0.0000f, 1.0000f, 0.0725f, 0.0082f, 0.6488f, 0.9225f,
                              0.8582f, 0.5474f, 0.0725f, 0.0082f, 0.6488f, 0.9225f, 0.8582f,
                              0.5474f, 0.3725f, 0.3082f, 0.5567f, 0.6225f, 0.3082f, 0.5935f,
                              0.3725f, 0.5582f, 0.5103f, 0.6225f, 0.5582f, 0.5503f};
  for (int k = 0; k < 34; ++k) EXPECT_NEAR(f[k], expected[k], 5.1e-5) << "feature " << k;
}

TEST(TankObservation, HandComputedFeaturesOfAnUnusualState) {
  auto d = make_tank();
  TankSnapshot s = d->snapshot(0);
  // Blue carries the red flag, has just fired; red is dead and parked at (-50, -50).
  pose(s.tank[kBlue], 400.0, 100.0, 90.0);
  s.tank[kBlue].carrying = 1;
  s.tank[kBlue].reload = 2;
  s.flag[kRed].carrier = kBlue;
  s.flag[kRed].x = 400.0;
  s.flag[kRed].y = 100.0;
  pose(s.tank[kRed], -50.0, -50.0, 10.0);
  s.tank[kRed].dead = 1;
  s.tank[kRed].reload = 37;
  s.flag[kBlue].x = 200.0;  // dropped earlier, away from home
  s.flag[kBlue].y = 600.0;
  d->restore(0, s);
  float f[34];
  d->compute_frame(0, f);
  auto bearing = [](double dx, double dy) {
    double b = std::atan2(dy, dx) * 180.0 / M_PI;
    return b < 0 ? b + 360.0 : b;
  };
  auto wrap = [](double v) { return v < -180 ? v + 360 : (v > 180 ? v - 360 : v); };
  EXPECT_EQ(f[0], 1.0f);
  EXPECT_EQ(f[1], 1.0f);
  EXPECT_FLOAT_EQ(f[2], 0.98f);
  EXPECT_FLOAT_EQ(f[3], 450.0f / 850.0f);
  EXPECT_FLOAT_EQ(f[4], 150.0f / 850.0f);
  EXPECT_NEAR(f[5], (wrap(10.0 - bearing(450.0, 150.0)) + 180.0) / 360.0, 1e-6);
  EXPECT_NEAR(f[6], (wrap(90.0 - bearing(-450.0, -150.0)) + 180.0) / 360.0, 1e-6);
  EXPECT_EQ(f[7], 0.0f);
  EXPECT_EQ(f[8], 0.0f);
  EXPECT_FLOAT_EQ(f[9], 0.63f);
  EXPECT_FLOAT_EQ(f[10], 200.0f / 800.0f);
  EXPECT_FLOAT_EQ(f[11], 500.0f / 800.0f);
  EXPECT_NEAR(f[12], (wrap(90.0 - bearing(-200.0, 500.0)) + 180.0) / 360.0, 1e-6);
  // The carried flag sits on blue: zero offsets, bearing 0 by definition.
  EXPECT_EQ(f[13], 0.0f);
  EXPECT_EQ(f[14], 0.0f);
  EXPECT_NEAR(f[15], (90.0 + 180.0) / 360.0, 1e-6);
  EXPECT_FLOAT_EQ(f[31], 100.0f / 800.0f);
  EXPECT_FLOAT_EQ(f[32], 400.0f / 800.0f);
  EXPECT_NEAR(f[33], (wrap(90.0 - bearing(100.0, 400.0)) + 180.0) / 360.0, 1e-6);
}

TEST(TankObservation, ResetGivesThreeZeroFramesThenTheCurrentOne) {
  auto d = make_tank();
  std::vector<float> obs(136, -1.0f);
  d->reset(0, 7, obs.data());
  for (int k = 0; k < 102; ++k) EXPECT_EQ(obs[k], 0.0f) << k;
  float f[34];
  d->compute_frame(0, f);
  for (int k = 0; k < 34; ++k) EXPECT_EQ(obs[102 + k], f[k]) << k;
  EXPECT_EQ(obs[102 + 2], 1.0f);  // reloaded
}

TEST(TankObservation, EachStepShiftsTheWindowByOneFrameOldestFirst) {
  auto d = make_tank(1, TankOptions{});
  std::vector<float> prev(136);
  d->reset(0, 3, prev.data());
  for (int t = 0; t < 300; ++t) {
    std::array<float, 3> a = {0.5f, std::sin(t * 0.1f), t % 50 == 0 ? 1.0f : -1.0f};
    const StepResult r = step1(*d, a);
    for (int k = 0; k < 102; ++k) ASSERT_EQ(r.obs[k], prev[k + 34]) << "step " << t << " " << k;
    float f[34];
    d->compute_frame(0, f);
    for (int k = 0; k < 34; ++k) ASSERT_EQ(r.obs[102 + k], f[k]);
    std::vector<float> again(136);
    d->observation(0, again.data());
    ASSERT_EQ(again, r.obs);
    prev = r.obs;
  }
}

TEST(TankObservation, VelocityExtensionAppendsSpeedAndTurn) {
  TankOptions o = quiet_options();
  o.obs_blue_velocity = true;
  auto d = make_tank(1, o);
  ASSERT_EQ(d->spec().observation.dim(), 144);
  std::vector<float> obs(144);
  d->reset(0, 5, obs.data());
  EXPECT_FLOAT_EQ(obs[108 + 34], 1.0f);  // pre-roll speed 4
  EXPECT_FLOAT_EQ(obs[108 + 35], 0.5f);  // pre-roll turn 0
  const StepResult r = step1(*d, {0.0f, -0.5f, -1.0f});
  EXPECT_FLOAT_EQ(r.obs[108 + 34], 0.5f);
  EXPECT_FLOAT_EQ(r.obs[108 + 35], (-3.5f + 7.0f) / 14.0f);
  // Indices 0-33 of every frame are those of the reference layout.
  float f[36];
  d->compute_frame(0, f);
  for (int k = 0; k < 36; ++k) EXPECT_EQ(r.obs[108 + k], f[k]);
}

}  // namespace
}  // namespace tp::tank
