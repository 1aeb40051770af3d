// One instance's Bullet world: table, floor, object and the floating gripper, stepped per env step.
#pragma once

#include <array>
#include <memory>

#include "engine/arm/arm_model.h"

class btCollisionShape;
class btRigidBody;
class btTypedConstraint;
class btDefaultCollisionConfiguration;
class btCollisionDispatcher;
class btBroadphaseInterface;
class btSequentialImpulseConstraintSolver;
class btDiscreteDynamicsWorld;

namespace tp::arm {

enum class FrictionCombine { kMax, kProduct };

// Collision shapes of one task, shared read-only by every instance's world.
struct ArmShapes {
  explicit ArmShapes(const ArmModel& model);
  ~ArmShapes();
  std::unique_ptr<btCollisionShape> table, floor, object, palm, finger;
};

// Kinematic state of one rigid body, stored bit-exactly (Bullet keeps rotations as matrices).
struct BodyState {
  std::array<float, 9> basis;
  std::array<float, 3> origin, lin_vel, ang_vel, interp_lin_vel, interp_ang_vel;
};

// Everything that defines a world between env steps (the contact caches are rebuilt at every
// step start, see ArmWorld::canonicalize).
struct WorldState {
  static constexpr int kMaxBodies = 4;
  std::array<BodyState, kMaxBodies> bodies;
};

// What the observation is computed from, in world coordinates (double for the Euler angles).
struct WorldReadout {
  std::array<double, 3> grip, grip_vel, obj, obj_vel, obj_ang_vel;
  std::array<double, 4> obj_quat;             // (w, x, y, z)
  std::array<double, 9> obj_rot;              // row-major local-to-world rotation matrix
  std::array<double, 2> finger_q, finger_qd;  // right, left
};

class ArmWorld {
 public:
  ArmWorld(const ArmModel& model, const ArmShapes& shapes, FrictionCombine friction);
  ~ArmWorld();
  ArmWorld(const ArmWorld&) = delete;
  ArmWorld& operator=(const ArmWorld&) = delete;

  // One env step: re-anchor the gripper target at its current position plus action_scale * a[0:3]
  // (clamped to the workspace), set the finger servo targets from a[3], then run the substeps.
  // `a` must already be finite and inside [-1, 1]^4.
  void step(const std::array<float, 4>& a);

  // Moves the object to rest at (x, y, z) with identity orientation and zero velocity.
  void place_object(double x, double y, double z);
  // Places the gripper's grip point at p with zero velocity and the fingers closed.
  void place_gripper(const Vec3& p);
  // Grows Bullet's contact arrays to their largest possible size (no allocation afterwards).
  void reserve_contact_capacity();
  // Runs n substeps holding the gripper target at its current position (scene settling).
  void settle(int n);

  void save(WorldState& out) const;
  void load(const WorldState& in);

  WorldReadout read() const;
  bool finite() const;
  int body_count() const { return num_bodies_; }

 private:
  void substep();
  void close_fingers();
  void canonicalize();
  void add_bodies();
  void remove_bodies();
  btRigidBody* make_body(double mass, btCollisionShape* shape, const Vec3& pos,
                         const Vec3& friction);

  const ArmModel& model_;
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::unique_ptr<btRigidBody> table_, floor_;
  // Dynamic bodies in a fixed order: palm, object, right finger, left finger.
  std::array<std::unique_ptr<btRigidBody>, WorldState::kMaxBodies> bodies_;
  std::array<std::unique_ptr<btTypedConstraint>, 2> finger_joints_;
  int num_bodies_ = 0;
  std::array<double, 3> target_{};
  std::array<double, 2> finger_ctrl_{};
};

}  // namespace tp::arm
