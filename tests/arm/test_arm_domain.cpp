// Tests of the arm domains: determinism, sampling, observation layout, gripper response,
// demonstrators, reward modes, bad actions, divergence handling and snapshots.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <vector>

#include "core/rng.h"
#include "engine/arm/arm_domain.h"

namespace tp::arm {
namespace {

std::unique_ptr<ArmDomain> make(const std::string& task, int n, Config cfg = {}) {
  auto d = task == "slide" ? make_slide_domain(n, cfg) : make_pickplace_domain(n, cfg);
  cfg.reject_unknown(task);
  return std::unique_ptr<ArmDomain>(static_cast<ArmDomain*>(d.release()));
}

struct Bufs {
  std::vector<float> act, obs, rew;
  std::vector<uint8_t> term, trunc;
  explicit Bufs(int n) : act(n * 4, 0.0f), obs(n * 28), rew(n), term(n), trunc(n) {}
  void step(ArmDomain& d, int b, int e) {
    d.step(b, e, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
  }
};

// A mixed policy: the demonstrator on even steps, per-instance random actions on odd ones.
void fill_actions(ArmDomain& d, int b, int e, int step, std::vector<Rng>& rng, Bufs& buf) {
  d.demonstrate(b, e, buf.act.data());
  if (step % 2 == 1) {
    for (int i = b; i < e; ++i) {
      for (int k = 0; k < 4; ++k) buf.act[4 * i + k] = static_cast<float>(rng[i].uniform(-1, 1));
    }
  }
}

TEST(ArmDomain, DeterministicAcrossRangeSplitsAndThreads) {
  const int n = 6, steps = 25;
  std::vector<std::vector<float>> runs;
  for (int split : {0, 1, 2}) {
    auto d = make("pickplace", n);
    Bufs buf(n);
    std::vector<Rng> rng;
    for (int i = 0; i < n; ++i) {
      d->reset(i, derive_seed(11, i), buf.obs.data());
      rng.push_back(Rng::stream(5, i));
    }
    for (int s = 0; s < steps; ++s) {
      if (split == 0) {
        fill_actions(*d, 0, n, s, rng, buf);
        buf.step(*d, 0, n);
      } else {
        const int cut = split == 1 ? 2 : 5;
        auto work = [&](int b, int e) {
          fill_actions(*d, b, e, s, rng, buf);
          buf.step(*d, b, e);
        };
        std::thread t(work, cut, n);
        work(0, cut);
        t.join();
      }
    }
    runs.push_back(buf.obs);
  }
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[2].data(), runs[0].size() * sizeof(float)));
}

TEST(ArmDomain, InstanceDependsOnlyOnItsSeed) {
  auto big = make("slide", 16);
  auto one = make("slide", 1);
  Bufs bb(16), b1(1);
  const int i = 13;
  for (int k = 0; k < 16; ++k) big->reset(k, derive_seed(3, k), bb.obs.data());
  one->reset(0, derive_seed(3, i), b1.obs.data());
  for (int s = 0; s < 30; ++s) {
    big->demonstrate(0, 16, bb.act.data());
    one->demonstrate(0, 1, b1.act.data());
    bb.step(*big, 0, 16);
    b1.step(*one, 0, 1);
    ASSERT_EQ(0, std::memcmp(&bb.obs[28 * i], b1.obs.data(), 28 * sizeof(float))) << "step " << s;
  }
}

TEST(ArmDomain, ResetSamplingRanges) {
  for (const std::string task : {"pickplace", "slide"}) {
    auto d = make(task, 1);
    const ArmModel& m = d->model();
    const Vec3 g0 = d->initial_grip();
    Bufs buf(1);
    int in_air = 0;
    const int trials = 400;
    for (int t = 0; t < trials; ++t) {
      d->reset(0, derive_seed(77, t), buf.obs.data());
      const float* o = buf.obs.data();
      const double ox = o[3] - g0[0], oy = o[4] - g0[1];
      EXPECT_LE(std::fabs(ox), m.object_range + 1e-6);
      EXPECT_LE(std::fabs(oy), m.object_range + 1e-6);
      EXPECT_GE(std::sqrt(ox * ox + oy * oy), m.min_object_distance - 1e-6);
      EXPECT_NEAR(o[5], d->height_offset(), 1e-6);
      for (int k = 0; k < 2; ++k) {
        EXPECT_LE(std::fabs(o[25 + k] - g0[k] - m.target_offset[k]), m.target_range + 1e-6);
      }
      EXPECT_GE(o[27], d->height_offset() - 1e-6);
      EXPECT_LE(o[27], d->height_offset() + m.goal_air_max + 1e-6);
      if (o[27] > d->height_offset() + 1e-6) ++in_air;
      // The gripper starts at the settled start position, fingers closed.
      for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(o[k], static_cast<float>(g0[k]));
    }
    if (task == "pickplace") {
      EXPECT_GT(in_air, trials * 0.4);
      EXPECT_LT(in_air, trials * 0.6);
    } else {
      EXPECT_EQ(in_air, 0);
      // The slide goal lies beyond the gripper's reach: the puck has to slide there.
      EXPECT_GT(m.target_offset[0] - m.target_range + g0[0], m.workspace_max[0] - 0.1);
    }
  }
}

TEST(ArmDomain, ObservationLayoutOfConstructedState) {
  auto d = make("pickplace", 1);
  Bufs buf(1);
  d->reset(0, 9, buf.obs.data());
  const double psi = 0.3;
  const Vec3 pos{1.30, 0.70, 0.55}, v{0.2, -0.1, 0.05}, w{0.5, 0.25, -1.0};
  d->set_object_pose(0, pos, {std::cos(psi / 2), 0, 0, std::sin(psi / 2)}, v, w);
  d->set_goal(0, {1.2, 0.8, 0.6});
  const float* o = &d->instances().policy_obs[0];
  const float* g = &d->instances().grip[0];
  const float* gv = &d->instances().grip_vel[0];
  for (int k = 0; k < 3; ++k) {
    EXPECT_FLOAT_EQ(o[k], g[k]);
    EXPECT_NEAR(o[3 + k], pos[k], 1e-6);
    EXPECT_NEAR(o[6 + k], pos[k] - g[k], 1e-6);
    EXPECT_NEAR(o[14 + k], (v[k] - gv[k]) * 0.04, 1e-6);
    EXPECT_NEAR(o[17 + k], w[k] * 0.04, 1e-6);
    EXPECT_NEAR(o[20 + k], gv[k] * 0.04, 1e-7);
  }
  EXPECT_NEAR(o[25], 1.2, 1e-6);
  EXPECT_NEAR(o[26], 0.8, 1e-6);
  EXPECT_NEAR(o[27], 0.6, 1e-6);
  // Euler convention (spec §4.3): rotation about z -> (0, 0, psi); about x -> (phi, 0, 0).
  EXPECT_NEAR(o[11], 0.0, 1e-6);
  EXPECT_NEAR(o[12], 0.0, 1e-6);
  EXPECT_NEAR(o[13], psi, 1e-6);
  const double phi = -0.4;
  d->set_object_pose(0, pos, {std::cos(phi / 2), std::sin(phi / 2), 0, 0}, v, w);
  EXPECT_NEAR(o[11], phi, 1e-6);
  EXPECT_NEAR(o[12], 0.0, 1e-6);
  EXPECT_NEAR(o[13], 0.0, 1e-6);
  d->set_object_pose(0, pos, {1, 0, 0, 0}, v, w);
  for (int k = 11; k < 14; ++k) EXPECT_EQ(o[k], 0.0f);
  // Fingers start closed: q = 0 (right, then left).
  EXPECT_NEAR(o[9], 0.0, 1e-3);
  EXPECT_NEAR(o[10], 0.0, 1e-3);
}

TEST(ArmDomain, FullActionMovesAboutThreeCentimetresPerStep) {
  for (const std::string task : {"pickplace", "slide"}) {
    for (const std::string physics : {"faithful", "fast"}) {
      SCOPED_TRACE(physics);
      Config cfg;
      cfg.set("physics", physics);
      auto d = make(task, 1, cfg);
      Bufs buf(1);
      d->reset(0, 4, buf.obs.data());
      d->set_object_pose(0, {1.1, 1.05, d->height_offset()}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0});
      // Slide starts on the table: move along -y there (x is near the reach limit).
      const int axis = task == "slide" ? 1 : 0;
      const float dir = task == "slide" ? -1.0f : 1.0f;
      buf.act = {0, 0, 0, 0};
      buf.act[axis] = dir;
      for (int s = 0; s < 4; ++s) {
        const float before = d->instances().grip[axis];
        buf.step(*d, 0, 1);
        const double moved = dir * (d->instances().grip[axis] - before);
        EXPECT_GT(moved, 0.026) << task << " step " << s;
        EXPECT_LT(moved, 0.034) << task << " step " << s;
      }
      // The reach limit stops the gripper near workspace_max.x.
      buf.act = {1, 0, 0, 0};
      for (int s = 0; s < 25; ++s) buf.step(*d, 0, 1);
      EXPECT_NEAR(d->instances().grip[0], d->model().workspace_max[0], 0.01);
    }
  }
}

TEST(ArmDomain, DemonstratorsGraspLiftAndPlace) {
  for (const std::string demo : {"three_branch", "four_phase"}) {
    for (const std::string physics : {"faithful", "fast"}) {
      SCOPED_TRACE(physics);
      Config cfg;
      cfg.set("demonstrator", demo);
      cfg.set("physics", physics);
      auto d = make("pickplace", 1, cfg);
      Bufs buf(1);
      d->reset(0, 21, buf.obs.data());
      const Vec3 goal{d->initial_grip()[0] - 0.05, d->initial_grip()[1] + 0.1, 0.75};
      d->set_goal(0, goal);
      double max_z = 0.0;
      for (int s = 0; s < 50; ++s) {
        d->demonstrate(0, 1, buf.act.data());
        for (int k = 0; k < 4; ++k) {
          EXPECT_GE(buf.act[k], -1.0f);
          EXPECT_LE(buf.act[k], 1.0f);
        }
        buf.step(*d, 0, 1);
        max_z = std::max(max_z, static_cast<double>(d->instances().obj[2]));
        EXPECT_EQ(buf.term[0], 0);
      }
      EXPECT_EQ(buf.trunc[0], 1);
      EXPECT_GT(max_z, 0.7) << demo;
      double info[4];
      d->episode_info(0, info);
      EXPECT_EQ(info[0], 1.0) << demo << " final distance " << info[2];
      EXPECT_EQ(info[1], 1.0);
      // Held in the air between the fingers, not resting on the table.
      EXPECT_GT(d->instances().finger_q[0], 0.015);
      EXPECT_LT(d->instances().finger_q[0], 0.03);
    }
  }
}

// A small batch of episodes per policy: guards the fidelity numbers of docs/arm.md against
// regressions (the 1000-episode figures come from bench/arm_fidelity.cpp).
int successes(const std::string& task, const std::string& demo, const std::string& policy,
              bool any) {
  Config cfg;
  if (!demo.empty()) cfg.set("demonstrator", demo);
  const int n = 16;
  auto d = make(task, n, cfg);
  Bufs buf(n);
  for (int i = 0; i < n; ++i) d->reset(i, derive_seed(99, i), buf.obs.data());
  for (int s = 0; s < 50; ++s) {
    if (policy == "demonstrator") {
      d->demonstrate(0, n, buf.act.data());
    } else {
      std::fill(buf.act.begin(), buf.act.end(), 0.0f);
    }
    buf.step(*d, 0, n);
  }
  int count = 0;
  for (int i = 0; i < n; ++i) {
    double info[4];
    d->episode_info(i, info);
    count += (any ? info[1] : info[0]) > 0.5;
  }
  return count;
}

TEST(ArmDomain, PolicySuccessRatesOnASmallBatch) {
  EXPECT_GE(successes("pickplace", "three_branch", "demonstrator", false), 15);
  EXPECT_GE(successes("pickplace", "four_phase", "demonstrator", false), 15);
  EXPECT_LE(successes("pickplace", "", "idle", false), 3);
  EXPECT_GE(successes("slide", "push", "demonstrator", true), 3);
  EXPECT_LE(successes("slide", "", "idle", true), 1);
}

TEST(ArmDomain, SlideFingersStayClosedAndPushScriptTouchesPuck) {
  auto d = make("slide", 1);
  Bufs buf(1);
  d->reset(0, 8, buf.obs.data());
  Rng rng(5);
  for (int s = 0; s < 50; ++s) {
    for (int k = 0; k < 4; ++k) buf.act[k] = static_cast<float>(rng.uniform(-1, 1));
    buf.act[3] = s % 2 ? 1.0f : -1.0f;
    buf.step(*d, 0, 1);
    for (int k : {9, 10, 23, 24}) ASSERT_EQ(buf.obs[k], 0.0f) << "index " << k;
  }
  d->reset(0, 8, buf.obs.data());
  const float x0 = buf.obs[3], y0 = buf.obs[4];
  for (int s = 0; s < 50; ++s) {
    d->demonstrate(0, 1, buf.act.data());
    EXPECT_EQ(buf.act[3], 0.0f);
    buf.step(*d, 0, 1);
  }
  EXPECT_GT(std::hypot(buf.obs[3] - x0, buf.obs[4] - y0), 0.1) << "the push script moves the puck";
}

// The finger bodies themselves, not only the observation: after every step both sit at q = 0
// and move with the palm, also while the jaw pushes the puck sideways and a[3] asks to open.
TEST(ArmWorld, SlideFingerBodiesAreClosedAfterEveryStep) {
  const ArmModel model = default_arm_model(Task::kSlide);
  ArmShapes shapes(model);
  ArmWorld world(model, shapes, FrictionCombine::kMax);
  world.place_gripper(0, model.gripper_start);
  // The puck just beside the jaw in +y, so the pushes below press it against a finger.
  world.place_object(0, model.gripper_start[0], model.gripper_start[1] + 0.045,
                     model.table_top() + model.object_half[2]);
  Rng rng(11);
  const double puck_y0 = world.read(0).obj[1];
  double pushed = 0;
  for (int s = 0; s < 40; ++s) {
    const float side_push = s < 20 ? 1.0f : static_cast<float>(rng.uniform(-1, 1));
    world.command(
        0, {static_cast<float>(rng.uniform(-0.3, 0.3)), side_push, -0.2f, s % 2 ? 1.0f : -1.0f});
    world.run(model.substeps);
    WorldState st;
    world.save(0, st);
    const auto& palm = st.bodies[0];
    for (int k = 0; k < 2; ++k) {
      const auto& f = st.bodies[2 + k];
      const double side = k == 0 ? 1.0 : -1.0;
      const double q =
          side * (static_cast<double>(f.origin[1]) - palm.origin[1]) - model.finger_base_y;
      EXPECT_NEAR(q, 0.0, 1e-6) << "step " << s << " finger " << k;
      EXPECT_EQ(f.lin_vel[1], palm.lin_vel[1]) << "step " << s << " finger " << k;
    }
    if (s == 19) pushed = world.read(0).obj[1] - puck_y0;
  }
  EXPECT_GT(pushed, 0.1) << "the jaw pushed the puck sideways";
}

TEST(ArmDomain, SlidePuckKickedAtOneMetrePerSecondStopsByFriction) {
  auto d = make("slide", 1);
  Bufs buf(1);
  d->reset(0, 7, buf.obs.data());
  d->set_object_pose(0, {1.3, 0.75, d->height_offset()}, {1, 0, 0, 0}, {1, 0, 0}, {0, 0, 0});
  float prev = 1.0f;
  std::vector<double> decel;
  for (int s = 0; s < 40; ++s) {
    buf.step(*d, 0, 1);
    const float v = d->instances().obj_vel[0];
    if (v > 0.25f) decel.push_back((prev - v) / 0.04);
    prev = v;
  }
  ASSERT_GE(decel.size(), 10u);
  double mean = 0;
  for (double a : decel) mean += a / decel.size();
  // mu g = 0.1 * 9.81: the original's 0.98 m/s^2 (spec 9.2).
  EXPECT_NEAR(mean, 0.98, 0.05);
  const ArmInstances& in = d->instances();
  EXPECT_LT(std::hypot(in.obj_vel[0], in.obj_vel[1]), 1e-3) << "stopped after 1.6 s";
  EXPECT_NEAR(in.obj[0], 1.3 + 0.5 / 0.98, 0.03) << "slid v^2 / 2a";
  EXPECT_NEAR(in.obj[1], 0.75, 0.005) << "slid straight";
}

TEST(ArmDomain, SlidePushScriptOftenPassesThroughTheGoal) {
  // The original's puck touches the goal in about half the episodes but ends there in about one in
  // five, mostly by sliding past it (spec 8.5); 64 fixed seeds here.
  const int n = 64;
  auto d = make("slide", n);
  Bufs buf(n);
  for (int i = 0; i < n; ++i) d->reset(i, derive_seed(42, i), buf.obs.data());
  std::vector<uint8_t> done(n, 0);
  for (int s = 0; s < 50; ++s) {
    d->demonstrate(0, n, buf.act.data());
    for (int i = 0; i < n; ++i) {
      if (done[i]) continue;
      buf.step(*d, i, i + 1);
      done[i] = buf.term[i] || buf.trunc[i];
    }
  }
  int final_success = 0, any_success = 0;
  for (int i = 0; i < n; ++i) {
    double info[4];
    d->episode_info(i, info);
    final_success += info[0] > 0.5;
    any_success += info[1] > 0.5;
  }
  EXPECT_GE(final_success, 6);
  EXPECT_LE(final_success, 22);
  EXPECT_GE(any_success, final_success + 10);
}

TEST(ArmDomain, RewardModesAtTheThreshold) {
  for (const std::string mode : {"plus_one", "original", "dense"}) {
    Config cfg;
    cfg.set("reward_mode", mode);
    auto d = make("pickplace", 1, cfg);
    const float a[6] = {1.0f, 0.5f, 0.5f, 1.0f, 0.5f, 0.5f};
    const float g[6] = {1.0f, 0.5f, 0.5f + 0.049f, 1.0f, 0.5f, 0.5f + 0.051f};
    float r[2];
    d->goal_reward(2, a, g, r);
    if (mode == "plus_one") {
      EXPECT_EQ(r[0], 1.0f);
      EXPECT_EQ(r[1], 0.0f);
    } else if (mode == "original") {
      EXPECT_EQ(r[0], 0.0f);
      EXPECT_EQ(r[1], -1.0f);
    } else {
      EXPECT_NEAR(r[0], -0.049, 1e-6);
      EXPECT_NEAR(r[1], -0.051, 1e-6);
    }
    // The step reward and the success flags agree with goal_reward on the current state.
    Bufs buf(1);
    d->reset(0, 3, buf.obs.data());
    const float* obj = &d->instances().obj[0];
    d->set_goal(0, {obj[0], obj[1] + 0.04, obj[2]});
    buf.step(*d, 0, 1);
    float ach[3], des[3], expect;
    d->achieved_goal(0, ach);
    d->desired_goal(0, des);
    d->goal_reward(1, ach, des, &expect);
    EXPECT_EQ(buf.rew[0], expect);
    double info[4];
    d->episode_info(0, info);
    EXPECT_EQ(info[0], 1.0);
    EXPECT_EQ(info[1], 1.0);
    EXPECT_NEAR(info[2], 0.04, 0.005);
    d->set_goal(0, {obj[0], obj[1] + 0.06, obj[2]});
    buf.step(*d, 0, 1);
    d->episode_info(0, info);
    EXPECT_EQ(info[0], 0.0);
    EXPECT_EQ(info[1], 1.0) << "success at an earlier step is remembered";
  }
}

TEST(ArmDomain, BadActionsFollowTheSanitisingRule) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  auto bad = make("pickplace", 1);
  auto good = make("pickplace", 1);
  Bufs bb(1), gb(1);
  bad->reset(0, 12, bb.obs.data());
  good->reset(0, 12, gb.obs.data());
  for (int s = 0; s < 30; ++s) {
    // NaN -> 0; +-Inf and out-of-range values clip to +-1.
    bb.act = {nan, inf, -1e30f, s % 2 ? 7.0f : -inf};
    gb.act = {0.0f, 1.0f, -1.0f, s % 2 ? 1.0f : -1.0f};
    bb.step(*bad, 0, 1);
    gb.step(*good, 0, 1);
    ASSERT_EQ(0, std::memcmp(bb.obs.data(), gb.obs.data(), 28 * sizeof(float)));
    for (float v : bb.obs) ASSERT_TRUE(std::isfinite(v));
    ASSERT_TRUE(std::isfinite(bb.rew[0]));
  }
}

TEST(ArmDomain, DivergenceEndsTheEpisodeCleanly) {
  auto d = make("pickplace", 2);
  Bufs buf(2);
  d->reset(0, 1, buf.obs.data());
  d->reset(1, 2, buf.obs.data());
  // Instance 0: the cube is knocked off the table; instance 1: the cube pops at 40 m/s.
  d->set_object_pose(0, {1.7, 0.75, 0.3}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0});
  d->set_object_pose(1, {1.15, 0.5, 0.6}, {1, 0, 0, 0}, {0, 0, 40}, {0, 0, 0});
  buf.step(*d, 0, 2);
  EXPECT_EQ(buf.term[0], 1);
  EXPECT_EQ(buf.term[1], 1);
  EXPECT_EQ(buf.trunc[0], 0);
  for (float v : buf.obs) EXPECT_TRUE(std::isfinite(v));
  // The rule can be switched off for falls only.
  Config cfg;
  cfg.set("end_on_fall", false);
  auto keep = make("pickplace", 1, cfg);
  keep->reset(0, 1, buf.obs.data());
  keep->set_object_pose(0, {1.7, 0.75, 0.3}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0});
  buf.step(*keep, 0, 1);
  EXPECT_EQ(buf.term[0], 0);
  // A state that went non-finite is rolled back; the episode ends with a finite observation.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  d->reset(0, 5, buf.obs.data());
  d->set_object_pose(0, {1.3, 0.6, d->height_offset()}, {1, 0, 0, 0}, {nan, 0, 0}, {0, 0, 0});
  buf.step(*d, 0, 1);
  EXPECT_EQ(buf.term[0], 1);
  for (int k = 0; k < 28; ++k) EXPECT_TRUE(std::isfinite(buf.obs[k])) << k;
  d->reset(0, 5, buf.obs.data());
  buf.step(*d, 0, 1);
  EXPECT_EQ(buf.term[0], 0) << "the instance is usable again after a reset";
  // An object flung absurdly far (beyond Bullet's bounding-box sanity limit) ends the episode, and
  // after the reset the instance simulates normally again: dropped in the air, the object falls.
  d->set_object_pose(0, {1.3, 0.6, 0.5}, {1, 0, 0, 0}, {1e30f, 0, 0}, {0, 0, 0});
  buf.step(*d, 0, 1);
  EXPECT_EQ(buf.term[0], 1);
  d->reset(0, 5, buf.obs.data());
  d->set_object_pose(0, {1.3, 0.6, 0.6}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0});
  buf.step(*d, 0, 1);
  EXPECT_LT(buf.obs[5], 0.6f - 0.005f) << "the object falls";
  // A non-finite state can never be loaded.
  auto state = d->get_state(0);
  const float bad = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(state.data() + 8 + 9 * sizeof(float), &bad, sizeof bad);  // body 0 origin.x
  EXPECT_THROW(d->set_state(0, state), ConfigError);
}

TEST(ArmDomain, SnapshotRoundTripIsExact) {
  for (const std::string task : {"pickplace", "slide"}) {
    Config cfg;
    if (task == "pickplace") cfg.set("demonstrator", std::string("four_phase"));
    auto d = make(task, 3, cfg);
    Bufs buf(3);
    for (int i = 0; i < 3; ++i) d->reset(i, derive_seed(40, i), buf.obs.data());
    for (int s = 0; s < 12; ++s) {
      d->demonstrate(0, 3, buf.act.data());
      buf.step(*d, 0, 3);
    }
    const auto snap = d->get_state(1);
    std::vector<float> first;
    for (int s = 0; s < 15; ++s) {
      d->demonstrate(1, 2, buf.act.data());
      buf.step(*d, 1, 2);
      first.insert(first.end(), &buf.obs[28], &buf.obs[56]);
    }
    // Restore into the same instance, and into another instance of a fresh domain.
    d->set_state(1, snap);
    auto other = make(task, 3, cfg);
    other->set_state(2, snap);
    EXPECT_EQ(other->get_state(2), snap);
    for (int s = 0; s < 15; ++s) {
      d->demonstrate(1, 2, buf.act.data());
      buf.step(*d, 1, 2);
      ASSERT_EQ(0, std::memcmp(&buf.obs[28], &first[28 * s], 28 * sizeof(float))) << task << s;
      other->demonstrate(2, 3, buf.act.data());
      buf.step(*other, 2, 3);
      ASSERT_EQ(0, std::memcmp(&buf.obs[56], &first[28 * s], 28 * sizeof(float))) << task << s;
    }
    EXPECT_THROW(d->set_state(0, std::vector<uint8_t>(5, 0)), ConfigError);
  }
}

TEST(ArmDomain, ConfigAndModelErrorsNameTheKey) {
  Config bad;
  bad.set("reward_mode", std::string("sparse"));
  try {
    make_pickplace_domain(1, bad);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("reward_mode"), std::string::npos);
  }
  EXPECT_THROW(parse_arm_model("task slide\n", "x"), ConfigError);  // missing keys
  try {
    parse_arm_model("task pick_and_place\nbogus 1\n", "m");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing key"), std::string::npos);
  }
  Config file;
  file.set("model_file", std::string(TP_SOURCE_DIR "/data/arm/slide.model"));
  EXPECT_THROW(make_pickplace_domain(1, file), ConfigError);  // the other task's model
  Config ok;
  ok.set("model_file", std::string(TP_SOURCE_DIR "/data/arm/pickplace.model"));
  EXPECT_NO_THROW(make_pickplace_domain(1, ok));
}

}  // namespace
}  // namespace tp::arm
