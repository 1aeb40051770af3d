// Small numeric helpers of the tank rules: the reference's angle conventions, rounding and action
// sanitising.
#pragma once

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

}  // namespace tp::tank
