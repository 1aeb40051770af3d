// Several arm instances in one Bullet world, each stepped bit-identically to a world of its own.
#include "engine/arm/slot_world.h"

namespace tp::arm {
namespace {

int island_of(const btPersistentManifold* m) {
  const int tag = m->getBody0()->getIslandTag();
  return tag >= 0 ? tag : m->getBody1()->getIslandTag();
}

int island_of(const btTypedConstraint* c) {
  const int tag = c->getRigidBodyA().getIslandTag();
  return tag >= 0 ? tag : c->getRigidBodyB().getIslandTag();
}

// The predicates Bullet sorts with (by island only, so the sort's permutation of equal keys is
// part of the result and must be reproduced by the same quickSort on the same sequence).
struct ManifoldIslandLess {
  bool operator()(const btPersistentManifold* a, const btPersistentManifold* b) const {
    return island_of(a) < island_of(b);
  }
};
struct JointIslandLess {
  bool operator()(const btTypedConstraint* a, const btTypedConstraint* b) const {
    return island_of(a) < island_of(b);
  }
};
struct IntLess {
  bool operator()(int a, int b) const { return a < b; }
};

}  // namespace

SlotBroadphase::SlotBroadphase(int slots, btCollisionConfiguration* config) {
  for (int s = 0; s < slots; ++s) {
    // Same capacity as a world of its own (8 proxies): the handle layout is part of the pair order.
    broadphases_.push_back(std::make_unique<btSimpleBroadphase>(8));
    dispatchers_.push_back(std::make_unique<btCollisionDispatcher>(config));
  }
}

SlotBroadphase::~SlotBroadphase() = default;

int SlotBroadphase::slot_of(const btBroadphaseProxy* proxy) {
  return static_cast<const btCollisionObject*>(proxy->m_clientObject)->getUserIndex3();
}

btBroadphaseProxy* SlotBroadphase::createProxy(const btVector3& aabb_min, const btVector3& aabb_max,
                                               int shape_type, void* user, int group, int mask,
                                               btDispatcher*) {
  const int s = static_cast<btCollisionObject*>(user)->getUserIndex3();
  return broadphases_[s]->createProxy(aabb_min, aabb_max, shape_type, user, group, mask,
                                      dispatchers_[s].get());
}

void SlotBroadphase::destroyProxy(btBroadphaseProxy* proxy, btDispatcher*) {
  const int s = slot_of(proxy);
  broadphases_[s]->destroyProxy(proxy, dispatchers_[s].get());
}

void SlotBroadphase::setAabb(btBroadphaseProxy* proxy, const btVector3& aabb_min,
                             const btVector3& aabb_max, btDispatcher*) {
  const int s = slot_of(proxy);
  broadphases_[s]->setAabb(proxy, aabb_min, aabb_max, dispatchers_[s].get());
}

void SlotBroadphase::getAabb(btBroadphaseProxy* proxy, btVector3& aabb_min,
                             btVector3& aabb_max) const {
  broadphases_[slot_of(proxy)]->getAabb(proxy, aabb_min, aabb_max);
}

void SlotBroadphase::rayTest(const btVector3& from, const btVector3& to,
                             btBroadphaseRayCallback& callback, const btVector3& aabb_min,
                             const btVector3& aabb_max) {
  for (auto& b : broadphases_) b->rayTest(from, to, callback, aabb_min, aabb_max);
}

void SlotBroadphase::aabbTest(const btVector3& aabb_min, const btVector3& aabb_max,
                              btBroadphaseAabbCallback& callback) {
  for (auto& b : broadphases_) b->aabbTest(aabb_min, aabb_max, callback);
}

void SlotBroadphase::getBroadphaseAabb(btVector3& aabb_min, btVector3& aabb_max) const {
  aabb_min.setValue(-BT_LARGE_FLOAT, -BT_LARGE_FLOAT, -BT_LARGE_FLOAT);
  aabb_max.setValue(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT);
}

SlotWorld::SlotWorld(SlotBroadphase* broadphase, btDispatcher* dispatcher,
                     btConstraintSolver* solver, btCollisionConfiguration* config)
    : ArmDynamicsWorld(dispatcher, broadphase, solver, config), slot_broadphase_(broadphase) {
  for (int s = 0; s < broadphase->slots(); ++s) slots_.push_back(std::make_unique<Slot>());
}

SlotWorld::~SlotWorld() = default;

void SlotWorld::add_body(int s, btRigidBody* body, int group, int mask) {
  body->setUserIndex3(s);
  addRigidBody(body, group, mask);
  if (body->isStaticOrKinematicObject()) {
    // What Bullet's island manager stores for static bodies every substep; they never change.
    body->setIslandTag(-1);
    body->setCompanionId(-2);
  } else {
    slots_[s]->dynamic.push_back(body);
  }
}

void SlotWorld::add_joint(int s, btTypedConstraint* joint) {
  addConstraint(joint, true);
  slots_[s]->joints.push_back(joint);
}

void SlotWorld::performDiscreteCollisionDetection() {
  updateAabbs();
  btDispatcherInfo& info = getDispatchInfo();
  for (int s = 0; s < slot_broadphase_->slots(); ++s) {
    btSimpleBroadphase& broadphase = slot_broadphase_->broadphase(s);
    btCollisionDispatcher& dispatcher = slot_broadphase_->dispatcher(s);
    broadphase.calculateOverlappingPairs(&dispatcher);
    dispatcher.dispatchAllCollisionPairs(broadphase.getOverlappingPairCache(), info, &dispatcher);
  }
}

// Island tags per slot as btSimulationIslandManager::updateActivationState/findUnions and
// btDiscreteDynamicsWorld::calculateSimulationIslands compute them for a world of the slot alone:
// dynamic bodies numbered in the order added, united over the pair cache, then over the joints.
void SlotWorld::calculateSimulationIslands() {
  for (int s = 0; s < static_cast<int>(slots_.size()); ++s) {
    Slot& sl = *slots_[s];
    const int n = sl.dynamic.size();
    for (int k = 0; k < n; ++k) {
      sl.dynamic[k]->setIslandTag(k);
      sl.dynamic[k]->setCompanionId(-1);
      sl.dynamic[k]->setHitFraction(1);
    }
    sl.islands.reset(n);
    btOverlappingPairCache* pairs = slot_broadphase_->broadphase(s).getOverlappingPairCache();
    const int num_pairs = pairs->getNumOverlappingPairs();
    btBroadphasePair* pair = num_pairs ? pairs->getOverlappingPairArrayPtr() : nullptr;
    for (int i = 0; i < num_pairs; ++i) {
      const auto* a = static_cast<const btCollisionObject*>(pair[i].m_pProxy0->m_clientObject);
      const auto* b = static_cast<const btCollisionObject*>(pair[i].m_pProxy1->m_clientObject);
      if (a && a->mergesSimulationIslands() && b && b->mergesSimulationIslands()) {
        sl.islands.unite(a->getIslandTag(), b->getIslandTag());
      }
    }
    for (int j = 0; j < sl.joints.size(); ++j) {
      const btTypedConstraint* c = sl.joints[j];
      if (!c->isEnabled()) continue;
      const btRigidBody& a = c->getRigidBodyA();
      const btRigidBody& b = c->getRigidBodyB();
      if (!a.isStaticOrKinematicObject() && !b.isStaticOrKinematicObject()) {
        sl.islands.unite(a.getIslandTag(), b.getIslandTag());
      }
    }
    for (int k = 0; k < n; ++k) sl.dynamic[k]->setIslandTag(sl.islands.find(k));
  }
}

void SlotWorld::solveConstraints(btContactSolverInfo& info) {
  for (int s = 0; s < static_cast<int>(slots_.size()); ++s) solve_slot(s, info);
}

// btSimulationIslandManager::buildAndProcessIslands plus btDiscreteDynamicsWorld's island
// callback for one slot; a world of its own batches all its islands into one solveGroup call.
void SlotWorld::solve_slot(int s, btContactSolverInfo& info) {
  Slot& sl = *slots_[s];
  btCollisionDispatcher& dispatcher = slot_broadphase_->dispatcher(s);
  const int n = sl.dynamic.size();
  // Islands in ascending id, as after btUnionFind::sortIslands.
  btAlignedObjectArray<int>& ids = sl.island_ids;
  ids.resize(0);
  for (int k = 0; k < n; ++k) {
    const int id = sl.dynamic[k]->getIslandTag();
    if (ids.findLinearSearch(id) == ids.size()) ids.push_back(id);
  }
  ids.quickSort(IntLess());
  // Sleeping bookkeeping of buildIslands (the arm bodies never sleep; kept for exactness).
  for (int r = 0; r < ids.size(); ++r) {
    bool all_sleeping = true;
    for (int k = 0; k < n && all_sleeping; ++k) {
      const btRigidBody* b = sl.dynamic[k];
      if (b->getIslandTag() != ids[r]) continue;
      const int state = b->getActivationState();
      if (state == ACTIVE_TAG || state == DISABLE_DEACTIVATION) all_sleeping = false;
    }
    for (int k = 0; k < n; ++k) {
      btRigidBody* b = sl.dynamic[k];
      if (b->getIslandTag() != ids[r]) continue;
      if (all_sleeping) {
        b->setActivationState(ISLAND_SLEEPING);
      } else if (b->getActivationState() == ISLAND_SLEEPING) {
        b->setActivationState(WANTS_DEACTIVATION);
        b->setDeactivationTime(0);
      }
    }
  }
  // Every manifold of the slot (contactless ones too) touching an awake body, then sorted.
  sl.manifolds.resize(0);
  for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {
    btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
    const btCollisionObject* a = m->getBody0();
    const btCollisionObject* b = m->getBody1();
    if ((a && a->getActivationState() != ISLAND_SLEEPING) ||
        (b && b->getActivationState() != ISLAND_SLEEPING)) {
      if (dispatcher.needsResponse(a, b)) sl.manifolds.push_back(m);
    }
  }
  sl.manifolds.quickSort(ManifoldIslandLess());
  sl.sorted_joints.resize(0);
  for (int j = 0; j < sl.joints.size(); ++j) sl.sorted_joints.push_back(sl.joints[j]);
  sl.sorted_joints.quickSort(JointIslandLess());

  sl.batch_bodies.resize(0);
  sl.batch_manifolds.resize(0);
  sl.batch_joints.resize(0);
  const int num_manifolds = sl.manifolds.size();
  int next = 0;
  for (int r = 0; r < ids.size(); ++r) {
    const int id = ids[r];
    bool sleeping = true;
    for (int k = 0; k < n; ++k) {
      if (sl.dynamic[k]->getIslandTag() == id && sl.dynamic[k]->isActive()) sleeping = false;
    }
    int end = next;
    if (next < num_manifolds && island_of(sl.manifolds[next]) == id) {
      end = next + 1;
      while (end < num_manifolds && island_of(sl.manifolds[end]) == id) ++end;
    }
    if (!sleeping) {
      for (int k = 0; k < n; ++k) {
        if (sl.dynamic[k]->getIslandTag() == id) sl.batch_bodies.push_back(sl.dynamic[k]);
      }
      for (int i = next; i < end; ++i) sl.batch_manifolds.push_back(sl.manifolds[i]);
      // The island's joints: from the first with this id, as many as carry it.
      int first = -1, count = 0;
      for (int j = 0; j < sl.sorted_joints.size(); ++j) {
        if (island_of(sl.sorted_joints[j]) != id) continue;
        if (first < 0) first = j;
        ++count;
      }
      for (int j = 0; j < count; ++j) sl.batch_joints.push_back(sl.sorted_joints[first + j]);
    }
    next = end;
  }
  auto ptr = [](auto& a) { return a.size() ? &a[0] : nullptr; };
  m_constraintSolver->solveGroup(ptr(sl.batch_bodies), sl.batch_bodies.size(),
                                 ptr(sl.batch_manifolds), sl.batch_manifolds.size(),
                                 ptr(sl.batch_joints), sl.batch_joints.size(), info, m_debugDrawer,
                                 &dispatcher);
}

}  // namespace tp::arm
