// Blue's observation (spec §10): one 34-value frame per step, kept in a 4-frame ring per instance.
#include <immintrin.h>

#include <cmath>

#include "engine/tank/tank_domain.h"
#include "engine/tank/tank_math.h"

namespace tp::tank {
namespace {

// Bearings feed only float observation features (nothing is rounded from them), so they use
// glibc's vector atan2 (libmvec, at most 4 ulp in double): four or two pairs per call instead of
// one scalar call each, the largest cost of a step otherwise.
#if defined(__AVX2__)
constexpr int kLanes = 4;
extern "C" __m256d _ZGVdN4vv_atan2(__m256d y, __m256d x);
inline void atan2_lanes(const double* y, const double* x, double* out) {
  _mm256_storeu_pd(out, _ZGVdN4vv_atan2(_mm256_loadu_pd(y), _mm256_loadu_pd(x)));
}
#else
constexpr int kLanes = 2;
extern "C" __m128d _ZGVbN2vv_atan2(__m128d y, __m128d x);
inline void atan2_lanes(const double* y, const double* x, double* out) {
  _mm_storeu_pd(out, _ZGVbN2vv_atan2(_mm_loadu_pd(y), _mm_loadu_pd(x)));
}
#endif

// The tank bearing plus one per flag, base and obstacle, rounded up to whole lanes.
constexpr int kMaxBearings = (1 + 4 + kMaxObstacles + kLanes - 1) / kLanes * kLanes;

// (wrap(heading - bearing) + 180) / 360, the "is it aiming at" feature.
inline float aim(double heading, double bearing) {
  return static_cast<float>((wrap180(heading - bearing) + 180.0) / 360.0);
}

}  // namespace

void TankDomain::compute_frame(int i, float* f) const {
  const TankArrays& B = d_.tank[kBlue];
  const TankArrays& R = d_.tank[kRed];
  const double bx = B.x[i], by = B.y[i], bh = B.heading[i];
  // Offsets from blue: red, the two flags, the two bases, then the obstacles.
  alignas(32) double dx[kMaxBearings], dy[kMaxBearings], rad[kMaxBearings];
  int m = 0;
  auto add = [&](double ox, double oy) {
    dx[m] = ox - bx;
    dy[m] = oy - by;
    ++m;
  };
  add(R.x[i], R.y[i]);
  add(d_.flag_x[kBlue][i], d_.flag_y[kBlue][i]);
  add(d_.flag_x[kRed][i], d_.flag_y[kRed][i]);
  add(model_.base[kBlue].centre.x, model_.base[kBlue].centre.y);
  add(model_.base[kRed].centre.x, model_.base[kRed].centre.y);
  for (const Square& ob : model_.obstacles) add(ob.centre.x, ob.centre.y);
  const int used = m;
  while (m % kLanes) dx[m] = dy[m] = 1.0, ++m;  // padding away from the special cases
  for (int k = 0; k < m; k += kLanes) atan2_lanes(dy + k, dx + k, rad + k);
  double bearing[kMaxBearings];
  for (int k = 0; k < used; ++k) {
    const double deg = rad[k] * kRadToDeg;
    bearing[k] = deg < 0 ? deg + 360.0 : deg;
  }
  // bearing(red -> blue) is the opposite direction; both are 0 for coincident tanks.
  const bool same = dx[0] == 0.0 && dy[0] == 0.0;
  const double back = same ? 0.0 : (bearing[0] < 180.0 ? bearing[0] + 180.0 : bearing[0] - 180.0);
  f[0] = B.carrying[i];
  f[1] = B.reload[i] == 2;
  f[2] = static_cast<float>((kReloadSteps - B.reload[i]) / 100.0);
  f[3] = static_cast<float>(std::fabs(dx[0]) / (model_.arena_w + kTankSize));
  f[4] = static_cast<float>(std::fabs(dy[0]) / (model_.arena_h + kTankSize));
  f[5] = aim(R.heading[i], back);
  f[6] = aim(bh, bearing[0]);
  f[7] = R.carrying[i];
  f[8] = R.reload[i] == 2;
  f[9] = static_cast<float>((kReloadSteps - R.reload[i]) / 100.0);
  const double inv_w = 1.0 / model_.arena_w, inv_h = 1.0 / model_.arena_h;
  float* o = f + 10;
  for (int k = 1; k < used; ++k, o += 3) {
    o[0] = static_cast<float>(std::fabs(dx[k]) * inv_w);
    o[1] = static_cast<float>(std::fabs(dy[k]) * inv_h);
    o[2] = aim(bh, bearing[k]);
  }
  if (opt_.obs_blue_velocity) {
    // §10.4: speed and turn of blue's most recent update; 0 and 0 while dead.
    const bool dead = B.dead[i];
    o[0] = dead ? 0.0f : static_cast<float>(B.applied_speed[i] / kTankMaxSpeed);
    o[1] = dead ? 0.5f : static_cast<float>((B.applied_turn[i] + kTankMaxTurn) / 14.0);
  }
}

void TankDomain::push_frame(int i) {
  const int slot = (d_.frame_head[i] + 1) % kStack;
  compute_frame(i, &d_.frames[(static_cast<size_t>(i) * kStack + slot) * frame_]);
  d_.frame_head[i] = static_cast<uint8_t>(slot);
}

}  // namespace tp::tank
