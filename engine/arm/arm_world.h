// The Bullet world of arm instances: table, floor, object and the floating gripper, stepped per env
// step.
#pragma once

#include <array>
#include <memory>
#include <vector>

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

class SlotBroadphase;
class SlotWorld;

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

// Everything that defines one instance between env steps (the contact caches are rebuilt at every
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

// One Bullet world holding `slots` instances of the task (one by default). Every slot has its own
// table, floor, object and gripper at the same coordinates; with several slots a SlotWorld keeps
// them from interacting and steps each exactly as a world of its own would (slot_world.h).
class ArmWorld {
 public:
  ArmWorld(const ArmModel& model, const ArmShapes& shapes, FrictionCombine friction, int slots = 1);
  ~ArmWorld();
  ArmWorld(const ArmWorld&) = delete;
  ArmWorld& operator=(const ArmWorld&) = delete;

  int slots() const { return static_cast<int>(slots_.size()); }

  // Starts an env step of slot s: drops its contact caches, re-anchors its gripper target at its
  // current position plus action_scale * a[0:3] (clamped to the workspace) and sets the finger
  // servo targets from a[3]. `a` must already be finite and inside [-1, 1]^4.
  void command(int s, const std::array<float, 4>& a);
  // Like command, but holds the gripper where it is with the finger servos closing (settling).
  void hold(int s);
  // Runs n substeps of every slot with the targets set by command/hold.
  void run(int n);
  // Grows Bullet's contact arrays to their largest possible size (no allocation afterwards).
  void reserve_contact_capacity();

  // Moves slot s's object to rest at (x, y, z) with identity orientation and zero velocity.
  void place_object(int s, double x, double y, double z);
  // Places slot s's grip point at p with zero velocity and the fingers closed.
  void place_gripper(int s, const Vec3& p);

  void save(int s, WorldState& out) const;
  void load(int s, const WorldState& in);

  WorldReadout read(int s) const;
  bool finite(int s) const;
  int body_count() const { return num_bodies_; }

 private:
  struct Slot {
    std::unique_ptr<btRigidBody> table, floor;
    // Dynamic bodies in a fixed order: palm, object, right finger, left finger.
    std::array<std::unique_ptr<btRigidBody>, WorldState::kMaxBodies> bodies;
    std::array<std::unique_ptr<btTypedConstraint>, 2> finger_joints;
    std::array<double, 3> target{};
    std::array<double, 2> finger_ctrl{};
  };
  void substep();
  void close_fingers(int s);
  void canonicalize(int s);
  void build_slot(int s, const ArmShapes& shapes, FrictionCombine friction);
  void add_body(int s, btRigidBody* body, int group, int mask);
  btRigidBody* make_body(double mass, btCollisionShape* shape, const Vec3& pos,
                         const Vec3& friction);

  const ArmModel& model_;
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  SlotBroadphase* slot_broadphase_ = nullptr;  // = broadphase_ when there are several slots
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  SlotWorld* slot_world_ = nullptr;  // = world_ when there are several slots
  std::vector<Slot> slots_;
  int num_bodies_ = 0;
};

}  // namespace tp::arm
