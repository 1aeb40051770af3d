// Small numeric helpers of the tank rules: the reference's angle conventions, rounding and action
// sanitising.
#pragma once

#include <cfloat>
#include <cmath>

namespace tp::tank {

inline constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// Bad-input rule for actions (docs/tank.md): NaN -> 0, everything else (including +-Inf) is
// clamped to [-1, 1].
inline double sanitize_action(float a) {
  if (std::isnan(a)) return 0.0;
  return a < -1.0f ? -1.0 : (a > 1.0f ? 1.0 : static_cast<double>(a));
}

// round(x, 2) of the reference (half-way cases are immaterial, spec §1).
inline double round2(double x) {
  return std::nearbyint(x * 100.0) / 100.0;
}

// Python's x % m for m > 0: the result has the sign of m.
inline double py_mod(double x, double m) {
  double r = std::fmod(x, m);
  if (r < 0) r += m;
  return r;
}

// atan2(y, x) in degrees mapped to [0, 360); 0 for the origin.
inline double bearing_deg(double y, double x) {
  double a = std::atan2(y, x) * kRadToDeg;
  if (a < 0) a += 360.0;
  return a;
}

inline double distance(double dx, double dy) {
  return std::sqrt(dx * dx + dy * dy);
}

// wrap(d) of spec §1: one correction into [-180, 180].
inline double wrap180(double d) {
  if (d < -180.0) return d + 360.0;
  if (d > 180.0) return d - 360.0;
  return d;
}

// The reference's signed_angle(u -> v) in degrees, without normalisation.
inline double signed_angle_deg(double ux, double uy, double vx, double vy) {
  return (std::atan2(vy, vx) - std::atan2(uy, ux)) * kRadToDeg;
}

// Rotates (x, y) by angle_deg as the reference's Vector2.rotate_ip does in the pygame it pins
// (1.9.6): the angle is reduced to [0, 360) before it is converted to radians, and rotations within
// FLT_EPSILON of a quarter turn are exact, so a turn smaller than about 1.2e-7 degrees leaves the
// direction unchanged (the heading still takes the turn).
inline void rotate_like_reference(double& x, double& y, double angle_deg) {
  constexpr double eps = FLT_EPSILON;
  double a = std::fmod(angle_deg, 360.0);
  if (a < 0) a += 360.0;
  const double sx = x, sy = y;
  if (std::fmod(a + eps, 90.0) < 2 * eps) {
    switch (static_cast<int>((a + eps) / 90)) {
      case 1:
        x = -sy;
        y = sx;
        break;
      case 2:
        x = -sx;
        y = -sy;
        break;
      case 3:
        x = sy;
        y = -sx;
        break;
      default:  // 0 (and just below 360, where pygame raises; unchanged here)
        break;
    }
    return;
  }
  const double r = a * M_PI / 180.0;
  const double s = std::sin(r), c = std::cos(r);
  x = c * sx - s * sy;
  y = s * sx + c * sy;
}

}  // namespace tp::tank
