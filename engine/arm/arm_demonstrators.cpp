// Scripted pick-and-place, slide and reach demonstrators, stepped once per env step per instance.
#include "engine/arm/arm_demonstrators.h"

#include <algorithm>
#include <cmath>

namespace tp::arm {
namespace {

double norm3(const double* v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

void write(float* act, double x, double y, double z, double g) {
  const double a[4] = {x, y, z, g};
  for (int k = 0; k < 4; ++k) act[k] = static_cast<float>(std::clamp(a[k], -1.0, 1.0));
}

void four_phase(const double* rel, const double* obj, const double* goal, DemoMemory& mem,
                float* act) {
  if (mem.phase == 0) {
    const double h[3] = {rel[0], rel[1], rel[2] + 0.03};
    const float now = static_cast<float>(norm3(h));
    // The original loop tests the hover error computed before its latest env step, so the hover
    // phase exits one step late (spec §8.1).
    const float tested = mem.has_prev ? mem.prev_hover : now;
    mem.prev_hover = now;
    mem.has_prev = 1;
    if (tested >= 0.005f) return write(act, 6 * h[0], 6 * h[1], 6 * h[2], 0.05);
    mem.phase = 1;
  }
  if (mem.phase == 1) {
    if (norm3(rel) >= 0.005) return write(act, 6 * rel[0], 6 * rel[1], 6 * rel[2], -0.005);
    mem.phase = 2;
  }
  if (mem.phase == 2) {
    const double d[3] = {goal[0] - obj[0], goal[1] - obj[1], goal[2] - obj[2]};
    if (norm3(d) >= 0.01) return write(act, 6 * d[0], 6 * d[1], 6 * d[2], -0.005);
    mem.phase = 3;
  }
  write(act, 0, 0, 0, -0.005);
}

void three_branch(const double* grip, const double* obj, const double* rel, double q_right,
                  const double* goal, float* act) {
  const double gap[3] = {grip[0] - obj[0], grip[1] - obj[1], grip[2] - obj[2]};
  if (norm3(gap) > 0.03) {
    write(act, 6 * rel[0], 6 * rel[1], 6 * (rel[2] + 0.03), 0.3);
  } else if (q_right >= 0.03) {
    write(act, 6 * rel[0], 6 * rel[1], 6 * rel[2], -0.3);
  } else {
    write(act, 6 * (goal[0] - obj[0]), 6 * (goal[1] - obj[1]), 6 * (goal[2] - obj[2]), -0.3);
  }
}

void slide_push(bool reward_variant, const double* grip, const double* obj, const double* goal,
                DemoMemory& mem, float* act) {
  const double threshold = reward_variant ? 0.07 : 0.08;
  const double gain_xy = reward_variant ? 4.0 : 10.0;
  const double gain_z = reward_variant ? 10.0 : 20.0;
  // Approach point 0.2 m behind the puck, on the side away from the goal, about 10 cm above it.
  const double theta = std::atan2(goal[1] - obj[1], goal[0] - obj[0]) + M_PI;
  const double p[3] = {obj[0] + 0.2 * std::cos(theta), obj[1] + 0.2 * std::sin(theta), 0.52};
  const double to_p[3] = {p[0] - grip[0], p[1] - grip[1], p[2] - grip[2]};
  double a[3] = {0, 0, 0};
  if (norm3(to_p) > threshold) {
    a[0] = gain_xy * to_p[0];
    a[1] = gain_xy * to_p[1];
    a[2] = gain_z * to_p[2];
  } else {
    mem.phase = 1;
  }
  const double to_obj[3] = {obj[0] - grip[0], obj[1] - grip[1], obj[2] - grip[2]};
  if (mem.phase >= 1) {
    if (mem.phase == 1 && norm3(to_obj) > 0.06) {
      a[0] = 10 * to_obj[0];
      a[1] = 10 * to_obj[1];
      a[2] = -1;
    } else {
      a[0] = 2 * (goal[0] - grip[0]);
      a[1] = 2 * (goal[1] - grip[1]);
      a[2] = 2 * (goal[2] - grip[2]);
      mem.phase = 2;
    }
  }
  if (reward_variant) {
    const double to_goal[3] = {goal[0] - grip[0], goal[1] - grip[1], goal[2] - grip[2]};
    if (norm3(to_obj) > norm3(to_goal)) mem.phase = 0;
  }
  write(act, a[0], a[1], a[2], 0);
}

// Gain 1 / action_scale: within 5 cm of the goal in an axis the drive's target is the goal itself,
// which the overdamped drive approaches without overshoot; farther away the action saturates (about
// 0.031 m per step). Gain 10 spends 0.65 more steps per episode outside the threshold, 30 saves
// 0.03 (measured over 500 episodes).
constexpr double kReachGain = 20.0;

void reach_straight(const double* grip, const double* goal, float* act) {
  write(act, kReachGain * (goal[0] - grip[0]), kReachGain * (goal[1] - grip[1]),
        kReachGain * (goal[2] - grip[2]), 0);
}

}  // namespace

void demonstrator_action(Demonstrator d, const float* obs, DemoMemory& mem, float* act) {
  double grip[3], obj[3], rel[3], goal[3];
  for (int k = 0; k < 3; ++k) {
    grip[k] = obs[k];
    obj[k] = obs[3 + k];
    rel[k] = obs[6 + k];
    goal[k] = obs[25 + k];
  }
  switch (d) {
    case Demonstrator::kThreeBranch:
      return three_branch(grip, obj, rel, obs[9], goal, act);
    case Demonstrator::kFourPhase:
      return four_phase(rel, obj, goal, mem, act);
    case Demonstrator::kSlidePush:
      return slide_push(false, grip, obj, goal, mem, act);
    case Demonstrator::kSlidePushReward:
      return slide_push(true, grip, obj, goal, mem, act);
    case Demonstrator::kReachStraight:
      return reach_straight(grip, goal, act);
  }
}

}  // namespace tp::arm
