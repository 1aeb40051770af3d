// Tests of several arm instances per Bullet world (instances_per_world): every instance must follow
// exactly the trajectory it follows in a world of its own, whatever its neighbours do.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "batch/vec_env.h"
#include "core/rng.h"
#include "engine/arm/arm_domain.h"
#include "engine/registry.h"

namespace tp::arm {
namespace {

std::unique_ptr<ArmDomain> make(const std::string& task, int n, int per_world) {
  Config cfg;
  cfg.set("instances_per_world", static_cast<double>(per_world));
  auto d = task == "slide"   ? make_slide_domain(n, cfg)
           : task == "reach" ? make_reach_domain(n, cfg)
                             : make_pickplace_domain(n, cfg);
  cfg.reject_unknown(task);
  return std::unique_ptr<ArmDomain>(static_cast<ArmDomain*>(d.release()));
}

// What happens to the instances besides plain stepping (applied between steps, single-threaded).
struct Disturbance {
  int step = 0;
  enum Kind { kLoadSnapshot, kBlowUp, kNaN, kEarlyReset } kind;
  int instance = 0;
};

// Everything observable from a run: per step, all observations, rewards and end flags, and the
// snapshot of every instance at `snapshot_step`.
struct Record {
  std::vector<float> obs, rew;
  std::vector<uint8_t> flags;
  std::vector<std::vector<uint8_t>> snapshots;
};

// n instances for `steps` steps: the demonstrator on even steps, per-instance random actions on
// odd ones; episode lengths differ per instance and an ended episode is reset at once with the
// instance's next seed, so resets fall at different times in neighbouring slots. `cuts` splits
// every step into ranges; with `threads` = 2 the two halves of the cuts run concurrently.
Record run(const std::string& task, int n, int per_world, int steps, std::vector<int> cuts,
           bool two_threads, const std::vector<Disturbance>& disturb = {}, int snapshot_step = -1) {
  auto d = make(task, n, per_world);
  EXPECT_EQ(d->chunk(), per_world);
  std::vector<float> act(n * 4), obs(n * 28), rew(n);
  std::vector<uint8_t> term(n), trunc(n);
  std::vector<Rng> rng;
  std::vector<int> episode(n, 0);
  for (int i = 0; i < n; ++i) {
    d->set_param(i, "max_steps", 17 + (7 * i) % 23);
    d->reset(i, derive_seed(21, i, 0), obs.data());
    rng.push_back(Rng::stream(9, i));
  }
  cuts.insert(cuts.begin(), 0);
  cuts.push_back(n);
  Record rec;
  std::vector<uint8_t> snap_source;
  for (int s = 0; s < steps; ++s) {
    for (const Disturbance& x : disturb) {
      if (x.step != s) continue;
      const int i = x.instance;
      switch (x.kind) {
        case Disturbance::kLoadSnapshot:
          d->set_state(i, snap_source);
          break;
        case Disturbance::kBlowUp:  // knocked away at an absurd speed: a pop, then a reset
          d->set_object_pose(i, {1.3, 0.7, 0.5}, {1, 0, 0, 0}, {1e30, 0, 0}, {0, 0, 0});
          break;
        case Disturbance::kNaN: {  // a non-finite state: rolled back by the divergence rule
          const double nan = std::numeric_limits<double>::quiet_NaN();
          d->set_object_pose(i, {1.3, 0.7, 0.43}, {1, 0, 0, 0}, {nan, 0, 0}, {0, 0, 0});
          break;
        }
        case Disturbance::kEarlyReset:
          d->reset(i, derive_seed(99, i, s), obs.data());
          break;
      }
    }
    if (s == 3) snap_source = d->get_state(n - 1);
    auto work = [&](int b, int e) {
      d->demonstrate(b, e, act.data());
      if (s % 2 == 1) {
        for (int i = b; i < e; ++i) {
          for (int k = 0; k < 4; ++k) act[4 * i + k] = static_cast<float>(rng[i].uniform(-1, 1));
        }
      }
      d->step(b, e, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
      for (int i = b; i < e; ++i) {
        if (term[i] || trunc[i]) d->reset(i, derive_seed(21, i, ++episode[i]), obs.data());
      }
    };
    const int ranges = static_cast<int>(cuts.size()) - 1;
    if (two_threads) {
      const int half = ranges / 2;
      std::thread t([&] {
        for (int r = half; r < ranges; ++r) work(cuts[r], cuts[r + 1]);
      });
      for (int r = 0; r < half; ++r) work(cuts[r], cuts[r + 1]);
      t.join();
    } else {
      for (int r = 0; r < ranges; ++r) work(cuts[r], cuts[r + 1]);
    }
    rec.obs.insert(rec.obs.end(), obs.begin(), obs.end());
    rec.rew.insert(rec.rew.end(), rew.begin(), rew.end());
    for (int i = 0; i < n; ++i) rec.flags.push_back(static_cast<uint8_t>(term[i] + 2 * trunc[i]));
    if (s == snapshot_step) {
      for (int i = 0; i < n; ++i) rec.snapshots.push_back(d->get_state(i));
    }
  }
  return rec;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Bit-equality of instance i's observations over all steps of two runs of n instances.
bool same_instance(const Record& a, const Record& b, int n, int i) {
  const size_t steps = a.rew.size() / n;
  for (size_t s = 0; s < steps; ++s) {
    const size_t off = (s * n + i) * 28;
    if (std::memcmp(&a.obs[off], &b.obs[off], 28 * sizeof(float)) != 0) return false;
    if (a.flags[s * n + i] != b.flags[s * n + i]) return false;
  }
  return true;
}

TEST(ArmWorldLayout, SeveralInstancesPerWorldAreBitIdenticalToOnePerWorld) {
  const int n = 13, steps = 70;  // 13: the last world is short for K = 4 and K = 8
  for (const std::string task : {"pickplace", "slide", "reach"}) {
    const Record ref = run(task, n, 1, steps, {}, false);
    for (int k : {4, 8}) {
      struct Variant {
        std::vector<int> cuts;
        bool two_threads;
        const char* what;
      };
      // Thread splits at world boundaries (the batch's contract), and single-threaded ranges
      // that cut worlds apart (stepped along and put back).
      const std::vector<Variant> variants = {{{}, false, "one range"},
                                             {{k}, true, "two threads"},
                                             {{3, 9}, false, "unaligned ranges"}};
      for (const Variant& v : variants) {
        const Record got = run(task, n, k, steps, v.cuts, v.two_threads);
        EXPECT_TRUE(same_bits(ref.obs, got.obs)) << task << " K=" << k << " " << v.what;
        EXPECT_TRUE(same_bits(ref.rew, got.rew)) << task << " K=" << k << " " << v.what;
        EXPECT_EQ(ref.flags, got.flags) << task << " K=" << k << " " << v.what;
      }
    }
  }
}

TEST(ArmWorldLayout, NeighbourResetsDivergenceAndSnapshotsDoNotLeak) {
  const int n = 10, steps = 45, k = 4;
  for (const std::string task : {"pickplace", "slide", "reach"}) {
    const Record ref = run(task, n, 1, steps, {}, false, {}, 30);
    // Instances 1-3 share world 0 with instance 0; 5 shares world 1 with 4, 6 and 7.
    const std::vector<Disturbance> disturb = {{8, Disturbance::kLoadSnapshot, 1},
                                              {10, Disturbance::kBlowUp, 2},
                                              {12, Disturbance::kNaN, 3},
                                              {14, Disturbance::kEarlyReset, 5},
                                              {20, Disturbance::kNaN, 2}};
    const Record got = run(task, n, k, steps, {}, false, disturb, 30);
    for (int i : {0, 4, 6, 7, 8, 9}) {
      EXPECT_TRUE(same_instance(ref, got, n, i)) << task << " instance " << i;
      // A snapshot does not depend on the layout either.
      EXPECT_EQ(ref.snapshots[i], got.snapshots[i]) << task << " instance " << i;
    }
    // The disturbed instances did change and stayed finite.
    EXPECT_FALSE(same_instance(ref, got, n, 2));
    for (float v : got.obs) ASSERT_TRUE(std::isfinite(v));
    // A snapshot taken with four instances per world continues bit-identically in a world of
    // its own.
    auto alone = make(task, 1, 1);
    auto shared = make(task, 8, k);
    std::vector<float> obs1(28), act1(4), obs8(8 * 28), act8(8 * 4, 0.0f), rew(8);
    std::vector<uint8_t> term(8), trunc(8);
    for (int i = 0; i < 8; ++i) shared->reset(i, derive_seed(4, i), obs8.data());
    for (int s = 0; s < 6; ++s) {
      shared->demonstrate(0, 8, act8.data());
      shared->step(0, 8, act8.data(), obs8.data(), rew.data(), term.data(), trunc.data());
    }
    alone->set_state(0, shared->get_state(6));
    for (int s = 0; s < 10; ++s) {
      shared->demonstrate(0, 8, act8.data());
      alone->demonstrate(0, 1, act1.data());
      ASSERT_EQ(0, std::memcmp(act1.data(), &act8[6 * 4], 4 * sizeof(float))) << task;
      shared->step(0, 8, act8.data(), obs8.data(), rew.data(), term.data(), trunc.data());
      alone->step(0, 1, act1.data(), obs1.data(), rew.data(), term.data(), trunc.data());
      ASSERT_EQ(0, std::memcmp(obs1.data(), &obs8[6 * 28], 28 * sizeof(float))) << task << s;
    }
  }
}

// Through the batch (auto-reset, thread pool splitting at chunk() boundaries): the same
// trajectories for K = 1, 4 and 8 with 1 and 2 threads.
TEST(ArmWorldLayout, VecEnvGivesTheSameResultsForEveryLayoutAndThreadCount) {
  const int n = 19, steps = 60;
  std::vector<float> ref;
  for (int k : {1, 4, 8}) {
    for (int threads : {1, 2}) {
      Config cfg;
      cfg.set("instances_per_world", static_cast<double>(k));
      auto env = std::make_unique<VecEnv>(make_domain("pickplace", n, cfg), 5, threads);
      std::vector<float> act(n * 4), trace;
      for (int s = 0; s < steps; ++s) {
        env->demonstrate(act.data());
        env->step(act.data());
        trace.insert(trace.end(), env->obs(), env->obs() + n * 28);
        trace.insert(trace.end(), env->reward(), env->reward() + n);
      }
      if (ref.empty()) {
        ref = trace;
      } else {
        EXPECT_TRUE(same_bits(ref, trace)) << "K=" << k << " threads=" << threads;
      }
    }
  }
}

TEST(ArmWorldLayout, OptionIsValidatedAndSetsTheChunk) {
  for (double bad : {0.0, -1.0, 2.5, 5000.0}) {
    Config cfg;
    cfg.set("instances_per_world", bad);
    try {
      make_pickplace_domain(4, cfg);
      ADD_FAILURE() << "accepted instances_per_world=" << bad;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("instances_per_world"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(make("slide", 5, 8)->chunk(), 8);
  EXPECT_EQ(make("slide", 5, 1)->chunk(), 1);
  // Default: one world per instance for small batches, eight instances per world from 128 on.
  EXPECT_EQ(make_slide_domain(127, Config{})->chunk(), 1);
  EXPECT_EQ(make_pickplace_domain(128, Config{})->chunk(), 8);
}

}  // namespace
}  // namespace tp::arm
