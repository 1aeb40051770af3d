// The Bullet world of an arm task: building its instances, the gripper drive and exact snapshots.
#include "engine/arm/arm_world.h"

#include "engine/arm/slot_world.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <mutex>

namespace tp::arm {
namespace {

// Collision groups: the gripper's parts never collide with each other (spec §6.2).
constexpr int kGroupStatic = 1, kGroupObject = 2, kGroupGripper = 4;

// MuJoCo combines two surfaces' friction coefficients by element-wise maximum (spec §6.3); Bullet
// multiplies them. Bodies flagged with CF_CUSTOM_MATERIAL_CALLBACK get the maximum rule here.
bool max_friction_callback(btManifoldPoint& cp, const btCollisionObjectWrapper* w0, int, int,
                           const btCollisionObjectWrapper* w1, int, int) {
  const btCollisionObject* a = w0->getCollisionObject();
  const btCollisionObject* b = w1->getCollisionObject();
  cp.m_combinedFriction = std::max(a->getFriction(), b->getFriction());
  cp.m_combinedSpinningFriction = std::max(a->getSpinningFriction(), b->getSpinningFriction());
  cp.m_combinedRollingFriction = std::max(a->getRollingFriction(), b->getRollingFriction());
  return true;
}

void install_friction_callback() {
  // gContactAddedCallback is process-wide; install it once, before any world steps.
  static std::once_flag once;
  std::call_once(once, [] { gContactAddedCallback = &max_friction_callback; });
}

btVector3 bt(const Vec3& v) {
  return btVector3(btScalar(v[0]), btScalar(v[1]), btScalar(v[2]));
}

// Prismatic joint between the palm and a finger, for bodies that never rotate: the finger keeps
// the palm's x and z (plus a fixed height offset) and slides along side * y with its joint
// position q in [0, q_max]. Two solver rows, three at a limit (Bullet's slider needs six).
class FingerJoint final : public btTypedConstraint {
 public:
  FingerJoint(btRigidBody& palm, btRigidBody& finger, double side, double base_y, double dz,
              double q_max)
      : btTypedConstraint(SLIDER_CONSTRAINT_TYPE, palm, finger),
        side_(btScalar(side)),
        base_y_(btScalar(base_y)),
        dz_(btScalar(dz)),
        q_max_(btScalar(q_max)) {}

  btScalar q() const {
    return side_ * (m_rbB.getCenterOfMassPosition().y() - m_rbA.getCenterOfMassPosition().y()) -
           base_y_;
  }

  void getInfo1(btConstraintInfo1* info) override {
    const btScalar q_now = q();
    limit_ = q_now < 0 ? -1 : (q_now > q_max_ ? 1 : 0);
    info->m_numConstraintRows = limit_ ? 3 : 2;
    info->nub = 6 - info->m_numConstraintRows;
  }

  void getInfo2(btConstraintInfo2* info) override {
    const btVector3 pa = m_rbA.getCenterOfMassPosition(), pb = m_rbB.getCenterOfMassPosition();
    const btScalar k = info->fps * info->erp;
    const int axes[2] = {0, 2};
    const btScalar offset[2] = {0, dz_};
    for (int r = 0; r < 2; ++r) {
      const int s = r * info->rowskip, a = axes[r];
      info->m_J1linearAxis[s + a] = 1;
      info->m_J2linearAxis[s + a] = -1;
      info->m_constraintError[s] = k * (pb[a] - pa[a] - offset[r]);
    }
    if (limit_) {
      // Stiff limit: most of the violation is corrected within one substep.
      const int s = 2 * info->rowskip;
      info->m_J1linearAxis[s + 1] = side_;
      info->m_J2linearAxis[s + 1] = -side_;
      const btScalar depth = limit_ > 0 ? q() - q_max_ : q();
      info->m_constraintError[s] = info->fps * btScalar(0.8) * depth;
      info->m_lowerLimit[s] = limit_ > 0 ? 0 : -SIMD_INFINITY;
      info->m_upperLimit[s] = limit_ > 0 ? SIMD_INFINITY : 0;
    }
  }

  void setParam(int, btScalar, int) override {}
  btScalar getParam(int, int) const override { return 0; }

 private:
  btScalar side_, base_y_, dz_, q_max_;
  int limit_ = 0;
};

}  // namespace

ArmShapes::ArmShapes(const ArmModel& m) {
  const btScalar margin = btScalar(m.collision_margin);
  table = std::make_unique<btBoxShape>(bt(m.table_half));
  table->setMargin(margin);
  // The floor is a wide slab rather than a plane: a plane's infinite bounding box would pair it
  // with every body at every substep.
  floor = std::make_unique<btBoxShape>(btVector3(5, 5, 0.1f));
  floor->setMargin(margin);
  if (m.object_shape == ObjectShape::kBox) {
    object = std::make_unique<btBoxShape>(bt(m.object_half));
  } else {
    object = std::make_unique<btCylinderShapeZ>(bt(m.object_half));
  }
  object->setMargin(margin);
  palm = std::make_unique<btBoxShape>(bt(m.palm_half));
  palm->setMargin(margin);
  finger = std::make_unique<btBoxShape>(bt(m.finger_half));
  finger->setMargin(margin);
}

ArmShapes::~ArmShapes() = default;

ArmWorld::ArmWorld(const ArmModel& model, const ArmShapes& shapes, FrictionCombine friction,
                   int slots)
    : model_(model) {
  install_friction_callback();
  // Small pools: a world has a handful of contact pairs per instance, and the default 4096-entry
  // pools cost about 4 MB per world.
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 32 * slots;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 64 * slots;
  collision_config_ = std::make_unique<btDefaultCollisionConfiguration>(info);
  // Several contact points per call for the puck, so a resting cylinder is stable from the first
  // substep after the contact cache is rebuilt.
  collision_config_->setConvexConvexMultipointIterations(3, 3);
  dispatcher_ = std::make_unique<btCollisionDispatcher>(collision_config_.get());
  // One solver per world: its scratch pools keep their size, so they are reserved with the world
  // (reserve_contact_capacity); a solver shared per thread would grow on each thread's first step.
  solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
  if (slots == 1) {
    broadphase_ = std::make_unique<btSimpleBroadphase>(8);
    world_ = std::make_unique<ArmDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(),
                                                collision_config_.get());
  } else {
    auto broadphase = std::make_unique<SlotBroadphase>(slots, collision_config_.get());
    slot_broadphase_ = broadphase.get();
    broadphase_ = std::move(broadphase);
    auto world = std::make_unique<SlotWorld>(slot_broadphase_, dispatcher_.get(), solver_.get(),
                                             collision_config_.get());
    slot_world_ = world.get();
    world_ = std::move(world);
  }
  world_->setGravity(btVector3(0, 0, btScalar(-9.81)));
  world_->setForceUpdateAllAabbs(false);  // the table and floor never move
  btContactSolverInfo& si = world_->getSolverInfo();
  si.m_numIterations = model.solver_iterations;
  // Without two friction directions a held cube creeps down between the fingers.
  si.m_solverMode |= SOLVER_USE_2_FRICTION_DIRECTIONS;
  si.m_splitImpulse = true;

  slots_.resize(slots);
  for (int s = 0; s < slots; ++s) build_slot(s, shapes, friction);
}

void ArmWorld::add_body(int s, btRigidBody* body, int group, int mask) {
  if (slot_world_) {
    slot_world_->add_body(s, body, group, mask);
  } else {
    world_->addRigidBody(body, group, mask);
  }
}

// Every slot is built at the same coordinates and in the same order as a world of its own, so
// its bodies, pairs and island numbering match one-world-per-instance exactly.
void ArmWorld::build_slot(int s, const ArmShapes& shapes, FrictionCombine friction) {
  const ArmModel& model = model_;
  Slot& sl = slots_[s];
  const bool custom = friction == FrictionCombine::kMax;
  auto material = [&](btRigidBody* b) {
    if (custom) {
      b->setCollisionFlags(b->getCollisionFlags() | btCollisionObject::CF_CUSTOM_MATERIAL_CALLBACK);
    }
  };
  sl.table.reset(make_body(0.0, shapes.table.get(), model.table_center, model.table_friction));
  sl.floor.reset(
      make_body(0.0, shapes.floor.get(), {0, 0, model.floor_z - 0.1}, model.table_friction));
  material(sl.table.get());
  material(sl.floor.get());
  add_body(s, sl.table.get(), kGroupStatic, kGroupObject | kGroupGripper);
  add_body(s, sl.floor.get(), kGroupStatic, kGroupObject | kGroupGripper);

  const Vec3& g = model.gripper_start;
  const Vec3 palm_pos{g[0], g[1], g[2] + model.palm_offset_z};
  const Vec3 palm_friction{model.finger_friction[0], model.object_friction[1],
                           model.object_friction[2]};
  auto& bodies = sl.bodies;
  bodies[0].reset(make_body(model.palm_mass, shapes.palm.get(), palm_pos, palm_friction));
  const Vec3 obj{model.object_settle_xy[0], model.object_settle_xy[1],
                 model.table_top() + model.object_half[2]};
  bodies[1].reset(make_body(model.object_mass, shapes.object.get(), obj, model.object_friction));
  bodies[1]->setDamping(btScalar(model.object_damping[0]), btScalar(model.object_damping[1]));
  if (model.object_upright) bodies[1]->setAngularFactor(btVector3(0, 0, 1));
  // Slide has fingers too, held closed (spec 3.4): the same bodies as pick-and-place rather than
  // one compound body, whose collision algorithm allocates whenever a contact pair is rebuilt.
  for (int k = 0; k < 2; ++k) {
    const double side = k == 0 ? +1.0 : -1.0;  // right finger toward +y
    const Vec3 p{g[0], g[1] + side * model.finger_base_y, g[2] + model.finger_offset_z};
    bodies[2 + k].reset(
        make_body(model.finger_mass, shapes.finger.get(), p, model.finger_friction));
  }
  num_bodies_ = 4;
  // Bullet multiplies the two bodies' restitutions. The object carries 1 and the static surfaces 0,
  // so only gripper-object contacts bounce, by the model's coefficient.
  for (int k = 0; k < num_bodies_; ++k) {
    bodies[k]->setRestitution(btScalar(k == 1 ? 1.0 : model.gripper_object_restitution));
  }
  for (int k = 0; k < num_bodies_; ++k) {
    btRigidBody* b = bodies[k].get();
    material(b);
    b->setActivationState(DISABLE_DEACTIVATION);
    if (k != 1) {
      // The gripper carries its own weight (the original arm's mocap weld does).
      // Rotation is locked, so the gyroscopic term would only cost time.
      b->setFlags((b->getFlags() | BT_DISABLE_WORLD_GRAVITY) &
                  ~BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY);
      b->setGravity(btVector3(0, 0, 0));
    }
  }
  // The gripper never rotates: its orientation is locked pointing down (spec §3.2), and the
  // fingers stay parallel to it (the slider's angular rows then carry nothing).
  bodies[0]->setAngularFactor(btVector3(0, 0, 0));
  for (int k = 2; k < num_bodies_; ++k) bodies[k]->setAngularFactor(btVector3(0, 0, 0));
  for (int k = 0; k < num_bodies_; ++k) {
    const bool object = k == 1;
    add_body(
        s, bodies[k].get(), object ? kGroupObject : kGroupGripper,
        object ? (kGroupStatic | kGroupObject | kGroupGripper) : (kGroupStatic | kGroupObject));
  }

  for (int k = 0; k < 2; ++k) {
    auto joint = std::make_unique<FingerJoint>(*bodies[0], *bodies[2 + k], k == 0 ? 1.0 : -1.0,
                                               model.finger_base_y,
                                               model.finger_offset_z - model.palm_offset_z,
                                               model.fingers_actuated ? model.finger_q_max : 0.0);
    if (slot_world_) {
      slot_world_->add_joint(s, joint.get());
    } else {
      world_->addConstraint(joint.get(), true);
    }
    sl.finger_joints[k] = std::move(joint);
  }
  const Vec3 start = model.gripper_start;
  sl.target = {start[0], start[1], start[2]};
}

ArmWorld::~ArmWorld() {
  for (int s = static_cast<int>(slots_.size()) - 1; s >= 0; --s) {
    Slot& sl = slots_[s];
    for (auto& j : sl.finger_joints) {
      if (j) world_->removeConstraint(j.get());
    }
    for (int k = num_bodies_ - 1; k >= 0; --k) world_->removeRigidBody(sl.bodies[k].get());
    world_->removeRigidBody(sl.floor.get());
    world_->removeRigidBody(sl.table.get());
  }
}

btRigidBody* ArmWorld::make_body(double mass, btCollisionShape* shape, const Vec3& pos,
                                 const Vec3& friction) {
  btVector3 inertia(0, 0, 0);
  if (mass > 0) shape->calculateLocalInertia(btScalar(mass), inertia);
  btRigidBody::btRigidBodyConstructionInfo ci(btScalar(mass), nullptr, shape, inertia);
  ci.m_startWorldTransform.setOrigin(bt(pos));
  ci.m_friction = btScalar(friction[0]);
  ci.m_spinningFriction = btScalar(friction[1]);
  ci.m_rollingFriction = btScalar(friction[2]);
  ci.m_restitution = 0;
  return new btRigidBody(ci);
}

// Bullet's contact caches (overlapping pairs, manifolds with warm-start impulses) depend on the
// history of the world. Dropping them at every env step makes the state between env steps exactly
// the bodies' kinematic state, so snapshots are complete and small and a restored world continues
// bit-identically. Within the step's substeps the caches work as usual.
void ArmWorld::canonicalize(int s) {
  btOverlappingPairCache* pairs = slot_broadphase_
                                      ? slot_broadphase_->broadphase(s).getOverlappingPairCache()
                                      : world_->getBroadphase()->getOverlappingPairCache();
  btDispatcher* dispatcher = slot_broadphase_ ? &slot_broadphase_->dispatcher(s)
                                              : static_cast<btDispatcher*>(dispatcher_.get());
  const Slot& sl = slots_[s];
  for (int k = 0; k < num_bodies_; ++k) {
    pairs->removeOverlappingPairsContainingProxy(sl.bodies[k]->getBroadphaseHandle(), dispatcher);
  }
}

void ArmWorld::substep() {
  const ArmModel& m = model_;
  for (Slot& sl : slots_) {
    btRigidBody* palm = sl.bodies[0].get();
    const btVector3 p = palm->getCenterOfMassPosition();
    const btVector3 v = palm->getLinearVelocity();
    // Spring-damper toward the held target, per unit mass, applied to every gripper body so the
    // joints only carry contact loads.
    const double grip[3] = {p.x(), p.y(), p.z() - m.palm_offset_z};
    double acc[3];
    for (int k = 0; k < 3; ++k) acc[k] = m.drive_kp * (sl.target[k] - grip[k]) - m.drive_kd * v[k];
    acc[2] -= m.gripper_sag_accel;
    const btVector3 a{btScalar(acc[0]), btScalar(acc[1]), btScalar(acc[2])};
    palm->applyCentralForce(a * btScalar(m.palm_mass));
    for (int k = 0; k < 2; ++k) {
      btRigidBody* f = sl.bodies[2 + k].get();
      const double side = k == 0 ? +1.0 : -1.0;
      const double q = side * (f->getCenterOfMassPosition().y() - p.y()) - m.finger_base_y;
      const double qd = side * (f->getLinearVelocity().y() - v.y());
      // Position servo without derivative term plus joint damping (spec §3.3).
      const double force = m.finger_kp * (sl.finger_ctrl[k] - q) - m.finger_kd * qd;
      const btVector3 fy(0, btScalar(side * force), 0);
      f->applyCentralForce(a * btScalar(m.finger_mass) + fy);
      palm->applyCentralForce(-fy);
    }
  }
  world_->stepSimulation(btScalar(m.physics_dt), 0, btScalar(m.physics_dt));
}

void ArmWorld::command(int s, const std::array<float, 4>& act) {
  const ArmModel& m = model_;
  Slot& sl = slots_[s];
  canonicalize(s);
  const WorldReadout r = read(s);
  for (int k = 0; k < 3; ++k) {
    const double t = r.grip[k] + m.action_scale * static_cast<double>(act[k]);
    sl.target[k] = std::clamp(t, m.workspace_min[k], m.workspace_max[k]);
  }
  if (m.fingers_actuated) {
    for (int k = 0; k < 2; ++k) {
      sl.finger_ctrl[k] =
          std::clamp(r.finger_q[k] + static_cast<double>(act[3]), 0.0, m.finger_ctrl_max);
    }
  }
}

void ArmWorld::hold(int s) {
  Slot& sl = slots_[s];
  canonicalize(s);
  const WorldReadout r = read(s);
  sl.target = r.grip;
  sl.finger_ctrl = {0.0, 0.0};
}

void ArmWorld::run(int n) {
  for (int i = 0; i < n; ++i) substep();
  if (!model_.fingers_actuated) {
    for (int s = 0; s < slots(); ++s) close_fingers(s);
  }
}

// Slide (spec 3.4): after every step the finger joints are forced back to q = 0, at rest relative
// to the palm.
void ArmWorld::close_fingers(int s) {
  const ArmModel& m = model_;
  Slot& sl = slots_[s];
  const btRigidBody* palm = sl.bodies[0].get();
  const btVector3 p = palm->getCenterOfMassPosition();
  const btVector3 v = palm->getLinearVelocity();
  for (int k = 0; k < 2; ++k) {
    btRigidBody* f = sl.bodies[2 + k].get();
    const double side = k == 0 ? +1.0 : -1.0;
    btTransform t = f->getCenterOfMassTransform();
    btVector3 o = t.getOrigin();
    o.setY(btScalar(p.y() + side * m.finger_base_y));
    t.setOrigin(o);
    f->setCenterOfMassTransform(t);
    btVector3 fv = f->getLinearVelocity();
    fv.setY(v.y());
    f->setLinearVelocity(fv);
  }
}

// Bullet's pair caches, manifold lists and solver pools grow to the largest contact set seen and
// then keep their size. One substep with every body heaped where the table meets the floor creates
// every pair the collision groups allow, each with a full manifold, so later steps never allocate.
void ArmWorld::reserve_contact_capacity() {
  std::vector<WorldState> saved(slots_.size());
  const btVector3 heap(btScalar(model_.table_center[0]), btScalar(model_.table_center[1]),
                       btScalar(model_.floor_z));
  for (int s = 0; s < slots(); ++s) {
    save(s, saved[s]);
    for (int k = 0; k < num_bodies_; ++k) {
      btTransform t = btTransform::getIdentity();
      t.setOrigin(heap);
      slots_[s].bodies[k]->setCenterOfMassTransform(t);
    }
    canonicalize(s);
  }
  world_->stepSimulation(btScalar(model_.physics_dt), 0, btScalar(model_.physics_dt));
  for (int s = 0; s < slots(); ++s) {
    canonicalize(s);
    load(s, saved[s]);
  }
}

void ArmWorld::place_object(int s, double x, double y, double z) {
  btRigidBody* o = slots_[s].bodies[1].get();
  btTransform t = btTransform::getIdentity();
  t.setOrigin(btVector3(btScalar(x), btScalar(y), btScalar(z)));
  o->setCenterOfMassTransform(t);
  o->setLinearVelocity(btVector3(0, 0, 0));
  o->setAngularVelocity(btVector3(0, 0, 0));
  o->setInterpolationLinearVelocity(btVector3(0, 0, 0));
  o->setInterpolationAngularVelocity(btVector3(0, 0, 0));
}

void ArmWorld::place_gripper(int s, const Vec3& g) {
  const ArmModel& m = model_;
  Slot& sl = slots_[s];
  auto put = [](btRigidBody* b, double x, double y, double z) {
    btTransform t = btTransform::getIdentity();
    t.setOrigin(btVector3(btScalar(x), btScalar(y), btScalar(z)));
    b->setCenterOfMassTransform(t);
    b->setLinearVelocity(btVector3(0, 0, 0));
    b->setAngularVelocity(btVector3(0, 0, 0));
  };
  put(sl.bodies[0].get(), g[0], g[1], g[2] + m.palm_offset_z);
  for (int k = 0; k < 2; ++k) {
    const double side = k == 0 ? +1.0 : -1.0;
    put(sl.bodies[2 + k].get(), g[0], g[1] + side * m.finger_base_y, g[2] + m.finger_offset_z);
  }
  sl.target = {g[0], g[1], g[2]};
}

void ArmWorld::save(int s, WorldState& out) const {
  const Slot& sl = slots_[s];
  for (int k = 0; k < num_bodies_; ++k) {
    const btRigidBody* b = sl.bodies[k].get();
    BodyState& st = out.bodies[k];
    const btMatrix3x3& basis = b->getWorldTransform().getBasis();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) st.basis[3 * r + c] = basis[r][c];
    }
    const btVector3 vecs[5] = {b->getWorldTransform().getOrigin(), b->getLinearVelocity(),
                               b->getAngularVelocity(), b->getInterpolationLinearVelocity(),
                               b->getInterpolationAngularVelocity()};
    std::array<float, 3>* dst[5] = {&st.origin, &st.lin_vel, &st.ang_vel, &st.interp_lin_vel,
                                    &st.interp_ang_vel};
    for (int j = 0; j < 5; ++j) {
      for (int c = 0; c < 3; ++c) (*dst[j])[c] = vecs[j][c];
    }
  }
}

void ArmWorld::load(int s, const WorldState& in) {
  Slot& sl = slots_[s];
  for (int k = 0; k < num_bodies_; ++k) {
    btRigidBody* b = sl.bodies[k].get();
    const BodyState& st = in.bodies[k];
    auto v = [](const std::array<float, 3>& a) { return btVector3(a[0], a[1], a[2]); };
    btTransform t;
    t.getBasis().setValue(st.basis[0], st.basis[1], st.basis[2], st.basis[3], st.basis[4],
                          st.basis[5], st.basis[6], st.basis[7], st.basis[8]);
    t.setOrigin(v(st.origin));
    b->setCenterOfMassTransform(t);
    b->setLinearVelocity(v(st.lin_vel));
    b->setAngularVelocity(v(st.ang_vel));
    b->setInterpolationLinearVelocity(v(st.interp_lin_vel));
    b->setInterpolationAngularVelocity(v(st.interp_ang_vel));
  }
}

WorldReadout ArmWorld::read(int s) const {
  const ArmModel& m = model_;
  const Slot& sl = slots_[s];
  WorldReadout r{};
  const btRigidBody* palm = sl.bodies[0].get();
  const btVector3 p = palm->getCenterOfMassPosition();
  const btVector3 v = palm->getLinearVelocity();
  r.grip = {p.x(), p.y(), p.z() - m.palm_offset_z};
  r.grip_vel = {v.x(), v.y(), v.z()};
  const btRigidBody* o = sl.bodies[1].get();
  const btTransform& ot = o->getWorldTransform();
  const btVector3 op = ot.getOrigin(), ov = o->getLinearVelocity(), ow = o->getAngularVelocity();
  r.obj = {op.x(), op.y(), op.z()};
  r.obj_vel = {ov.x(), ov.y(), ov.z()};
  r.obj_ang_vel = {ow.x(), ow.y(), ow.z()};
  const btQuaternion q = ot.getRotation();
  r.obj_quat = {q.w(), q.x(), q.y(), q.z()};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.obj_rot[3 * i + j] = ot.getBasis()[i][j];
  }
  if (m.fingers_actuated) {
    for (int k = 0; k < 2; ++k) {
      const btRigidBody* f = sl.bodies[2 + k].get();
      const double side = k == 0 ? +1.0 : -1.0;
      r.finger_q[k] =
          side * (static_cast<double>(f->getCenterOfMassPosition().y()) - p.y()) - m.finger_base_y;
      r.finger_qd[k] = side * (static_cast<double>(f->getLinearVelocity().y()) - v.y());
    }
  }
  return r;
}

bool ArmWorld::finite(int s) const {
  const Slot& sl = slots_[s];
  for (int k = 0; k < num_bodies_; ++k) {
    const btRigidBody* b = sl.bodies[k].get();
    const btVector3 vs[3] = {b->getWorldTransform().getOrigin(), b->getLinearVelocity(),
                             b->getAngularVelocity()};
    for (const btVector3& x : vs) {
      if (!std::isfinite(x.x()) || !std::isfinite(x.y()) || !std::isfinite(x.z())) return false;
    }
    const btMatrix3x3& basis = b->getWorldTransform().getBasis();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(basis[r][c])) return false;
      }
    }
  }
  return true;
}

}  // namespace tp::arm
