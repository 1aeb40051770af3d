// The constant model of one arm task (scene geometry, masses, frictions, gains, sampling ranges).
#pragma once

#include <array>
#include <string>

namespace tp::arm {

using Vec3 = std::array<double, 3>;

// kReach: the gripper itself must reach the goal; its object is parked out of reach (docs/arm.md).
enum class Task { kPickAndPlace, kSlide, kReach };
enum class ObjectShape { kBox, kCylinder };

// Values of a task model file (data/arm/*.model); see data/arm/README.md for the format.
struct ArmModel {
  Task task = Task::kPickAndPlace;
  double physics_dt = 0.002;
  int substeps = 20;
  int max_steps = 50;
  int solver_iterations = 10;

  Vec3 table_center{}, table_half{}, table_friction{};
  double floor_z = 0.0;

  ObjectShape object_shape = ObjectShape::kBox;
  Vec3 object_half{};  // box: half-extents; cylinder: (radius, radius, half-height)
  double object_mass = 2.0;
  Vec3 object_friction{};
  std::array<double, 2> object_damping{};
  std::array<double, 2> object_settle_xy{};
  bool object_upright = false;  // rotation locked to the z axis

  Vec3 gripper_start{};
  bool fingers_actuated = true;
  double palm_offset_z = 0.0;
  Vec3 palm_half{};
  double palm_mass = 10.0;
  double finger_offset_z = 0.02;
  Vec3 finger_half{};
  double finger_base_y = 0.0079;
  double finger_mass = 104.0;
  double finger_q_max = 0.05;
  double finger_ctrl_max = 0.2;
  double finger_kp = 30000.0;
  double finger_kd = 1000.0;
  Vec3 finger_friction{};
  // Restitution of gripper-object contacts; all other contacts are fully inelastic.
  double gripper_object_restitution = 0.0;
  double drive_kp = 650.0;
  double drive_kd = 29.0;
  double action_scale = 0.05;
  double gripper_sag_accel = 0.2;  // downward acceleration left uncompensated (m/s^2)
  Vec3 workspace_min{}, workspace_max{};
  double collision_margin = 0.001;

  double object_range = 0.15;
  double target_range = 0.15;
  Vec3 target_offset{};
  double min_object_distance = 0.1;
  double goal_air_prob = 0.5;
  double goal_air_max = 0.45;

  double max_object_speed = 5.0;
  double fall_margin = 0.05;

  double table_top() const { return table_center[2] + table_half[2]; }
};

// Parses a model from text; `origin` names the source in error messages. Throws ConfigError naming
// the file, line and key for unknown, missing, repeated or malformed entries.
ArmModel parse_arm_model(const std::string& text, const std::string& origin);
// Reads and parses a model file.
ArmModel load_arm_model(const std::string& path);
// The built-in model of a task ("pickplace", "slide" or "reach"), embedded from data/arm/ at build
// time.
ArmModel default_arm_model(Task task);

}  // namespace tp::arm
