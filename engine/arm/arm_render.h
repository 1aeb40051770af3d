// Cairo pictures of one arm episode: a top view and a side view with the trails of gripper and
// object.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/arm/arm_domain.h"

namespace tp::arm {

// What one picture needs from instance state at one step.
struct ArmFrame {
  Vec3 grip{}, obj{}, goal{};
  std::array<double, 4> obj_quat{1, 0, 0, 0};  // (w, x, y, z)
  std::array<double, 2> finger_q{};
  double distance = 0.0;
  double reward = 0.0;
};

ArmFrame capture_frame(const ArmDomain& domain, int i, double reward);

// Draws frames[0..upto] (trails) with the scene as at frames[upto]; writes a PNG. Throws
// std::runtime_error if the file cannot be written.
void draw_arm_png(const ArmModel& model, double threshold, const std::vector<ArmFrame>& frames,
                  int upto, const std::string& title, const std::string& path);

}  // namespace tp::arm
