// Checks that the arm domains allocate no memory after construction: stepping, demonstrating and
// resetting go through neither operator new nor Bullet's allocator.
//
// Its own test binary, because it replaces the global operator new to count calls.
#include <gtest/gtest.h>

#include <LinearMath/btAlignedAllocator.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "core/rng.h"
#include "engine/arm/arm_domain.h"

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void* counted_malloc(size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1);
    if (std::getenv("TP_TRAP")) __builtin_trap();
  }
  void* p = std::malloc(size ? size : 1);
  if (!p) throw std::bad_alloc();
  return p;
}

void* bullet_alloc(size_t size) {
  return counted_malloc(size);
}
void bullet_free(void* p) {
  std::free(p);
}

}  // namespace

void* operator new(size_t size) {
  return counted_malloc(size);
}
void* operator new[](size_t size) {
  return counted_malloc(size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, size_t) noexcept {
  std::free(p);
}

namespace tp::arm {
namespace {

// Counts allocations inside its scope.
class AllocationCounter {
 public:
  AllocationCounter() {
    g_allocations = 0;
    g_counting = true;
  }
  ~AllocationCounter() { g_counting = false; }
  long count() const { return g_allocations.load(); }
};

void run_without_allocating(const std::string& task, const std::string& physics, int per_world) {
  Config cfg;
  cfg.set("physics", physics);
  cfg.set("instances_per_world", static_cast<double>(per_world));
  const int n = 8;
  auto domain = task == "slide"   ? make_slide_domain(n, cfg)
                : task == "reach" ? make_reach_domain(n, cfg)
                                  : make_pickplace_domain(n, cfg);
  Domain& d = *domain;
  std::vector<float> act(n * 4), obs(n * 28), rew(n);
  std::vector<uint8_t> term(n), trunc(n);
  Rng rng = Rng::stream(3, 1);
  // From right after construction: resets, then the demonstrator on even steps and random actions
  // on odd ones, then random actions only (cubes knocked off the table, pucks pushed off its end),
  // with a reset whenever an episode ends.
  AllocationCounter counter;
  for (int i = 0; i < n; ++i) d.reset(i, derive_seed(3, i), obs.data());
  for (int s = 0; s < 300; ++s) {
    d.demonstrate(0, n, act.data());
    if (s % 2 || s >= 150) {
      for (float& a : act) a = static_cast<float>(rng.uniform(-1, 1));
    }
    d.step(0, n, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
    for (int i = 0; i < n; ++i) {
      if (term[i] || trunc[i]) d.reset(i, derive_seed(4, i, s), obs.data());
    }
  }
  EXPECT_EQ(counter.count(), 0) << task << " physics=" << physics
                                << " instances_per_world=" << per_world;
}

TEST(ArmAllocation, StepsAndResetsAllocateNothingAfterConstruction) {
  for (const std::string task : {"pickplace", "slide", "reach"}) {
    for (const std::string physics : {"faithful", "fast"}) {
      for (int per_world : {1, 4}) run_without_allocating(task, physics, per_world);
    }
  }
}

}  // namespace
}  // namespace tp::arm

int main(int argc, char** argv) {
  // Bullet's allocations go through the counter too; set before any world exists.
  btAlignedAllocSetCustom(&bullet_alloc, &bullet_free);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
