// Touch tests of the tank game: a cheap centre-distance broad phase in front of Box2D narrow-phase
// queries.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include <box2d/b2_circle_shape.h>
#include <box2d/b2_polygon_shape.h>

#include "engine/tank/tank_model.h"

namespace tp::tank {

// centre_distance: the reference rule |c1 - c2| < s1/2 + s2/2 + 10, evaluated in closed form in
//   double precision. It is exactly the overlap of circles of radius s/2 + 5 around each centre.
// box2d_circles: the same circles handed to Box2D's circle-circle narrow phase (float precision,
//   so it can differ from centre_distance only within ~1e-5 px of a threshold).
// box2d_true_shapes: Box2D on the true squares (rotated tank boxes, axis-aligned obstacles, bases,
//   flags, bullets), no margin; bullets are swept with time of impact over each step's motion.
enum class CollisionMode : uint8_t { kCentreDistance, kBox2dCircles, kBox2dTrueShapes };

CollisionMode parse_collision_mode(const std::string& name);
const char* collision_mode_name(CollisionMode mode);

class TankGeometry {
 public:
  TankGeometry(CollisionMode mode);

  CollisionMode mode() const { return mode_; }

  // Tank at (tx, ty) with heading h (deg) against an axis-aligned square of side `size`.
  bool tank_touches_square(double tx, double ty, double h, double sx, double sy, double size) const;
  // Two tanks (their boxes rotated by their headings in true-shapes mode).
  bool tanks_touch(double ax, double ay, double ah, double bx, double by, double bh) const;
  // A bullet now at (x, y) that was last tested at (px, py), against a square of side `size`
  // rotated by `angle` degrees centred at (sx, sy). Only true-shapes mode uses the sweep.
  bool bullet_touches(double px, double py, double x, double y, double sx, double sy, double size,
                      double angle) const;

  // Number of narrow-phase (Box2D) queries made through this object; for the benchmark and tests.
  uint64_t narrow_queries() const { return narrow_queries_.load(std::memory_order_relaxed); }

 private:
  bool circles(double dx, double dy, double size_a, double size_b) const;
  bool boxes(double dx, double dy, double size_a, double angle_a, double size_b,
             double angle_b) const;

  CollisionMode mode_;
  // Relaxed atomic: narrow queries are rare, so concurrent stepping does not contend on it.
  mutable std::atomic<uint64_t> narrow_queries_{0};
};

}  // namespace tp::tank
