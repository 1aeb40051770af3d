// A Bullet world that steps several independent instances ("slots") together, each as if alone.
#pragma once

#include <BulletCollision/CollisionDispatch/btUnionFind.h>
#include <btBulletDynamicsCommon.h>

#include <memory>
#include <vector>

namespace tp::arm {

// One broadphase and one dispatcher per slot behind Bullet's single-broadphase interface: bodies
// of different slots never pair, and each slot's contact pairs and manifolds are created, removed
// and ordered exactly as in a world holding that slot alone (Bullet's pair cache and manifold
// array remove by swapping with the last entry, so shared arrays would reorder one slot's contacts
// whenever another slot's contacts change). A body's slot is its collision object's user index 3.
class SlotBroadphase final : public btBroadphaseInterface {
 public:
  SlotBroadphase(int slots, btCollisionConfiguration* config);
  ~SlotBroadphase() override;

  int slots() const { return static_cast<int>(broadphases_.size()); }
  btSimpleBroadphase& broadphase(int s) { return *broadphases_[s]; }
  btCollisionDispatcher& dispatcher(int s) { return *dispatchers_[s]; }

  btBroadphaseProxy* createProxy(const btVector3& aabb_min, const btVector3& aabb_max,
                                 int shape_type, void* user, int group, int mask,
                                 btDispatcher* dispatcher) override;
  void destroyProxy(btBroadphaseProxy* proxy, btDispatcher* dispatcher) override;
  void setAabb(btBroadphaseProxy* proxy, const btVector3& aabb_min, const btVector3& aabb_max,
               btDispatcher* dispatcher) override;
  void getAabb(btBroadphaseProxy* proxy, btVector3& aabb_min, btVector3& aabb_max) const override;
  void rayTest(const btVector3& from, const btVector3& to, btBroadphaseRayCallback& callback,
               const btVector3& aabb_min, const btVector3& aabb_max) override;
  void aabbTest(const btVector3& aabb_min, const btVector3& aabb_max,
                btBroadphaseAabbCallback& callback) override;
  // Pairs are found slot by slot in SlotWorld::performDiscreteCollisionDetection.
  void calculateOverlappingPairs(btDispatcher*) override {}
  // The world-wide pair cache is always empty: every pair lives in its slot's cache.
  btOverlappingPairCache* getOverlappingPairCache() override { return &no_pairs_; }
  const btOverlappingPairCache* getOverlappingPairCache() const override { return &no_pairs_; }
  void getBroadphaseAabb(btVector3& aabb_min, btVector3& aabb_max) const override;
  void printStats() override {}

 private:
  static int slot_of(const btBroadphaseProxy* proxy);
  std::vector<std::unique_ptr<btSimpleBroadphase>> broadphases_;
  std::vector<std::unique_ptr<btCollisionDispatcher>> dispatchers_;
  btNullPairCache no_pairs_;
};

// btDiscreteDynamicsWorld without its continuous-collision pass: the arm bodies never set a CCD
// motion threshold, so that pass only recomputed every body's predicted transform and discarded
// it (about 2 % of a step). Results are bit-identical to the stock world.
class ArmDynamicsWorld : public btDiscreteDynamicsWorld {
 public:
  using btDiscreteDynamicsWorld::btDiscreteDynamicsWorld;

 protected:
  void createPredictiveContacts(btScalar) override {}
};

// btDiscreteDynamicsWorld with per-slot collision detection, islands and constraint solving.
// Everything Bullet does per body (gravity, damping, integration, AABBs) is the stock code; what
// couples bodies is redone per slot in the order Bullet 3.24 uses for a world holding only that
// slot: the union-find over the slot's pair cache and then its joints, the island-sorted manifold
// list (Bullet's own quickSort, including manifolds without contacts, since they shift the sort),
// joints sorted by island, and one solveGroup call per slot (so the solver's fixed body, iteration
// count and early exit are the slot's own). Bit-identity with one world per instance is what the
// arm tests check.
class SlotWorld final : public ArmDynamicsWorld {
 public:
  SlotWorld(SlotBroadphase* broadphase, btDispatcher* dispatcher, btConstraintSolver* solver,
            btCollisionConfiguration* config);
  ~SlotWorld() override;

  // Bodies and joints of slot s, added in the order a world of their own would hold them.
  void add_body(int s, btRigidBody* body, int group, int mask);
  void add_joint(int s, btTypedConstraint* joint);

  void performDiscreteCollisionDetection() override;
  void solveConstraints(btContactSolverInfo& info) override;

 protected:
  void calculateSimulationIslands() override;

 private:
  struct Slot {
    btAlignedObjectArray<btRigidBody*> dynamic;  // island tag index = position here
    btAlignedObjectArray<btTypedConstraint*> joints;
    btUnionFind islands;
    btAlignedObjectArray<int> island_ids;
    btAlignedObjectArray<btPersistentManifold*> manifolds;
    btAlignedObjectArray<btTypedConstraint*> sorted_joints;
    btAlignedObjectArray<btCollisionObject*> batch_bodies;
    btAlignedObjectArray<btPersistentManifold*> batch_manifolds;
    btAlignedObjectArray<btTypedConstraint*> batch_joints;
  };
  void solve_slot(int s, btContactSolverInfo& info);

  SlotBroadphase* slot_broadphase_;
  std::vector<std::unique_ptr<Slot>> slots_;
};

}  // namespace tp::arm
