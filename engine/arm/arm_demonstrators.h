// The scripted arm demonstrators (spec arm.md §8, and reach's) as functions of the policy input and
// a small memory.
#pragma once

#include <cstdint>

namespace tp::arm {

enum class Demonstrator {
  kThreeBranch,      // the authors' memoryless pick-and-place controller (§8.2), the paper's
  kFourPhase,        // the classic hover / descend-and-grasp / carry / hold script (§8.1)
  kSlidePush,        // the authors' slide script (§8.3)
  kSlidePushReward,  // its variant that produced the reward-phasing demonstrations (§8.3)
  kReachStraight,    // reach: proportional control straight at the goal (docs/arm.md)
};

// Per-instance script memory; cleared at every reset and saved in snapshots.
struct DemoMemory {
  int32_t phase = 0;        // four-phase: 0 hover, 1 descend, 2 carry, 3 hold; slide: mode 0..2
  float prev_hover = 0.0f;  // four-phase: hover error of the previous observation (the lag quirk)
  int32_t has_prev = 0;
};

// obs: the 28-value policy input (25 observation values, then the 3 desired-goal values).
// Writes an action in [-1, 1]^4 (the raw script output, clipped).
void demonstrator_action(Demonstrator d, const float* obs, DemoMemory& mem, float* act);

}  // namespace tp::arm
