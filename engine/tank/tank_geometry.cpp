// Touch tests: closed-form circles, Box2D circles, or Box2D polygons with swept bullets.
#include "engine/tank/tank_geometry.h"

#include <algorithm>
#include <cmath>

#include <box2d/b2_collision.h>
#include <box2d/b2_time_of_impact.h>

#include "core/config.h"

namespace tp::tank {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr double kSqrt2 = 1.4142135623730951;

// A square of side `size` centred on its body origin, with no polygon skin so that overlap means
// the true squares overlap.
b2PolygonShape square(double size) {
  b2PolygonShape s;
  s.SetAsBox(static_cast<float>(size / 2), static_cast<float>(size / 2));
  s.m_radius = 0.0f;
  return s;
}

}  // namespace

CollisionMode parse_collision_mode(const std::string& name) {
  if (name == "centre_distance") return CollisionMode::kCentreDistance;
  if (name == "box2d_circles") return CollisionMode::kBox2dCircles;
  if (name == "box2d_true_shapes") return CollisionMode::kBox2dTrueShapes;
  throw ConfigError("config key 'collision_mode' = '" + name +
                    "' is not allowed; allowed: centre_distance, box2d_circles, box2d_true_shapes");
}

const char* collision_mode_name(CollisionMode mode) {
  switch (mode) {
    case CollisionMode::kCentreDistance:
      return "centre_distance";
    case CollisionMode::kBox2dCircles:
      return "box2d_circles";
    default:
      return "box2d_true_shapes";
  }
}

TankGeometry::TankGeometry(CollisionMode mode) : mode_(mode) {}

bool TankGeometry::circles(double dx, double dy, double size_a, double size_b) const {
  const double reach = size_a / 2 + size_b / 2 + kTouchMargin;
  const double d2 = dx * dx + dy * dy;
  if (mode_ == CollisionMode::kCentreDistance) return d2 < reach * reach;
  // Broad phase: one px of slack covers the float rounding of the narrow phase.
  if (d2 >= (reach + 1) * (reach + 1)) return false;
  narrow_queries_.fetch_add(1, std::memory_order_relaxed);
  b2CircleShape a, b;
  a.m_radius = static_cast<float>(size_a / 2 + kTouchMargin / 2);
  b.m_radius = static_cast<float>(size_b / 2 + kTouchMargin / 2);
  // Coordinates relative to object a keep float precision near 1e-5 px anywhere in the arena.
  const b2Transform xa(b2Vec2(0.0f, 0.0f), b2Rot(0.0f));
  const b2Transform xb(b2Vec2(static_cast<float>(dx), static_cast<float>(dy)), b2Rot(0.0f));
  b2Manifold m;
  b2CollideCircles(&m, &a, xa, &b, xb);
  return m.pointCount > 0;
}

bool TankGeometry::boxes(double dx, double dy, double size_a, double angle_a, double size_b,
                         double angle_b) const {
  const double bound = (size_a + size_b) / 2 * kSqrt2;
  if (dx * dx + dy * dy >= bound * bound) return false;
  narrow_queries_.fetch_add(1, std::memory_order_relaxed);
  const b2PolygonShape a = square(size_a), b = square(size_b);
  const b2Transform xa(b2Vec2(0.0f, 0.0f), b2Rot(static_cast<float>(angle_a * kDegToRad)));
  const b2Transform xb(b2Vec2(static_cast<float>(dx), static_cast<float>(dy)),
                       b2Rot(static_cast<float>(angle_b * kDegToRad)));
  return b2TestOverlap(&a, 0, &b, 0, xa, xb);
}

bool TankGeometry::tank_touches_square(double tx, double ty, double h, double sx, double sy,
                                       double size) const {
  if (mode_ != CollisionMode::kBox2dTrueShapes) return circles(sx - tx, sy - ty, kTankSize, size);
  return boxes(sx - tx, sy - ty, kTankSize, h, size, 0.0);
}

bool TankGeometry::tanks_touch(double ax, double ay, double ah, double bx, double by,
                               double bh) const {
  if (mode_ != CollisionMode::kBox2dTrueShapes)
    return circles(bx - ax, by - ay, kTankSize, kTankSize);
  return boxes(bx - ax, by - ay, kTankSize, ah, kTankSize, bh);
}

bool TankGeometry::bullet_touches(double px, double py, double x, double y, double sx, double sy,
                                  double size, double angle) const {
  if (mode_ != CollisionMode::kBox2dTrueShapes) return circles(sx - x, sy - y, kBulletSize, size);
  // Broad phase: distance from the target centre to the swept segment against the sum of the
  // circumradii.
  const double bound = (kBulletSize + size) / 2 * kSqrt2;
  const double ux = x - px, uy = y - py;
  const double len2 = ux * ux + uy * uy;
  double s = 0.0;
  if (len2 > 0) s = std::clamp(((sx - px) * ux + (sy - py) * uy) / len2, 0.0, 1.0);
  const double cx = px + s * ux - sx, cy = py + s * uy - sy;
  if (cx * cx + cy * cy >= bound * bound) return false;
  if (len2 == 0) return boxes(sx - x, sy - y, kBulletSize, 0.0, size, angle);
  narrow_queries_.fetch_add(1, std::memory_order_relaxed);
  const b2PolygonShape bullet = square(kBulletSize), target = square(size);
  b2TOIInput in;
  in.proxyA.Set(&bullet, 0);
  in.proxyB.Set(&target, 0);
  // Target at the origin, bullet moving from its last tested position to its current one.
  in.sweepA.localCenter.SetZero();
  in.sweepA.c0.Set(static_cast<float>(px - sx), static_cast<float>(py - sy));
  in.sweepA.c.Set(static_cast<float>(x - sx), static_cast<float>(y - sy));
  in.sweepA.a0 = in.sweepA.a = 0.0f;
  in.sweepA.alpha0 = 0.0f;
  in.sweepB.localCenter.SetZero();
  in.sweepB.c0.SetZero();
  in.sweepB.c.SetZero();
  in.sweepB.a0 = in.sweepB.a = static_cast<float>(angle * kDegToRad);
  in.sweepB.alpha0 = 0.0f;
  in.tMax = 1.0f;
  b2TOIOutput out;
  b2TimeOfImpact(&out, &in);
  return out.state == b2TOIOutput::e_touching || out.state == b2TOIOutput::e_overlapped;
}

}  // namespace tp::tank
