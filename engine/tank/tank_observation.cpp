// Blue's observation (spec §10): one 34-value frame per step, kept in a 4-frame ring per instance.
#include <cmath>

#include "engine/tank/tank_domain.h"
#include "engine/tank/tank_math.h"

namespace tp::tank {
namespace {

// (wrap(heading - bearing(from -> to)) + 180) / 360, the "is it aiming at" feature.
inline float aim(double heading, double dx, double dy) {
  return static_cast<float>((wrap180(heading - bearing_deg(dy, dx)) + 180.0) / 360.0);
}

}  // namespace

void TankDomain::compute_frame(int i, float* f) const {
  const TankArrays& B = d_.tank[kBlue];
  const TankArrays& R = d_.tank[kRed];
  const double bx = B.x[i], by = B.y[i], bh = B.heading[i];
  const double rdx = R.x[i] - bx, rdy = R.y[i] - by;
  f[0] = B.carrying[i];
  f[1] = B.reload[i] == 2;
  f[2] = static_cast<float>((kReloadSteps - B.reload[i]) / 100.0);
  f[3] = static_cast<float>(std::fabs(rdx) / (model_.arena_w + kTankSize));
  f[4] = static_cast<float>(std::fabs(rdy) / (model_.arena_h + kTankSize));
  f[5] = aim(R.heading[i], -rdx, -rdy);
  f[6] = aim(bh, rdx, rdy);
  f[7] = R.carrying[i];
  f[8] = R.reload[i] == 2;
  f[9] = static_cast<float>((kReloadSteps - R.reload[i]) / 100.0);
  const double inv_w = 1.0 / model_.arena_w, inv_h = 1.0 / model_.arena_h;
  auto object = [&](float* o, double ox, double oy) {
    const double dx = ox - bx, dy = oy - by;
    o[0] = static_cast<float>(std::fabs(dx) * inv_w);
    o[1] = static_cast<float>(std::fabs(dy) * inv_h);
    o[2] = aim(bh, dx, dy);
  };
  object(f + 10, d_.flag_x[kBlue][i], d_.flag_y[kBlue][i]);
  object(f + 13, d_.flag_x[kRed][i], d_.flag_y[kRed][i]);
  object(f + 16, model_.base[kBlue].centre.x, model_.base[kBlue].centre.y);
  object(f + 19, model_.base[kRed].centre.x, model_.base[kRed].centre.y);
  float* o = f + 22;
  for (const Square& ob : model_.obstacles) {
    object(o, ob.centre.x, ob.centre.y);
    o += 3;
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
