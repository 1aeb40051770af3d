// The rule-based controllers: red's decision and autopilot (spec §11) and blue's mirrored
// demonstrator (§12).
#include <algorithm>
#include <cmath>

#include "engine/tank/tank_domain.h"
#include "engine/tank/tank_math.h"

namespace tp::tank {
namespace {

// Shared by red's autopilot and the demonstrator: the turn toward (dx, dy), rounded like the
// reference (Q23), and the speed that slows down inside the R_AUTO zone (Q4).
double steer_turn(double dir_x, double dir_y, double dx, double dy) {
  double theta = round2(signed_angle_deg(dir_x, dir_y, dx, dy));
  if (theta > 180) theta -= 360;
  if (theta < -180) theta += 360;
  return round2(std::clamp(theta, -kTankMaxTurn, kTankMaxTurn));
}

double steer_speed(double dist) {
  return dist < kRAuto ? round2(kTankMaxSpeed * dist / kRAuto) : kTankMaxSpeed;
}

}  // namespace

void TankDomain::red_decide(int i) {
  if (!d_.opponent_on[i]) return;
  TankArrays& R = d_.tank[kRed];
  const TankArrays& B = d_.tank[kBlue];
  if (R.dead[i]) return;
  if (R.carrying[i]) {
    R.dest_x[i] = model_.base[kRed].centre.x;
    R.dest_y[i] = model_.base[kRed].centre.y;
    R.dest_blue[i] = 0;
    return;
  }
  // Red never seeks the blue flag: the reference builds its AI before the flags exist, so the AI's
  // flag list is empty and it chases blue at any range (docs/tank.md, "The red AI as released").
  // It picks the flag up only by running over it. While blue is dead red keeps its last
  // destination: where blue died (kill() freezes it), its base after a capture, or its spawn.
  if (B.dead[i]) return;
  if (B.ghost[i] && B.ghost_counter[i] == 0) {
    // Blue has not moved since its respawn: the reference holds its position by value until then.
    R.dest_x[i] = B.x[i];
    R.dest_y[i] = B.y[i];
    R.dest_blue[i] = 0;
  } else {
    // Resolved at red's update time, after blue has moved (Q9).
    R.dest_blue[i] = 1;
  }
  const double d = distance(B.x[i] - R.x[i], B.y[i] - R.y[i]);
  // No aim check (Q21).
  if (d < kFireRange && R.reload[i] == 0 && d_.opponent_fire[i]) fire(i, kRed);
}

void TankDomain::red_autopilot(int i) {
  TankArrays& R = d_.tank[kRed];
  const TankArrays& B = d_.tank[kBlue];
  const double tx = R.dest_blue[i] ? B.x[i] : R.dest_x[i];
  const double ty = R.dest_blue[i] ? B.y[i] : R.dest_y[i];
  const double dx = tx - R.x[i], dy = ty - R.y[i];
  // Axis-aligned with the target: keep the previous turn (Q10).
  if (std::fabs(dx) > 1 && std::fabs(dy) > 1)
    R.turn[i] = steer_turn(R.dir_x[i], R.dir_y[i], dx, dy);
  R.speed[i] = steer_speed(distance(dx, dy));
}

void TankDomain::demonstrator(int i, float* act) const {
  const TankArrays& B = d_.tank[kBlue];
  const TankArrays& R = d_.tank[kRed];
  if (B.dead[i]) {
    act[0] = -1.0f;
    act[1] = 0.0f;
    act[2] = -1.0f;
    return;
  }
  double dest_x = B.x[i], dest_y = B.y[i];
  bool fire = false;
  if (B.carrying[i]) {
    dest_x = model_.base[kBlue].centre.x;
    dest_y = model_.base[kBlue].centre.y;
  } else {
    const double d = distance(R.x[i] - B.x[i], R.y[i] - B.y[i]);
    if (d_.flag_carrier[kRed][i] == kNoCarrier) {
      dest_x = d_.flag_x[kRed][i];
      dest_y = d_.flag_y[kRed][i];
    }
    if (!R.dead[i] && d < kSightRange) {
      dest_x = R.x[i];
      dest_y = R.y[i];
      fire = d < kFireRange;  // requested even while reloading (Q20)
    }
  }
  const double dx = dest_x - B.x[i], dy = dest_y - B.y[i];
  // Unlike red's autopilot, the demonstrator sets the turn to 0 when axis-aligned (Q10).
  double turn = 0.0;
  if (std::fabs(dx) > 1 && std::fabs(dy) > 1) {
    turn = steer_turn(B.dir_x[i], B.dir_y[i], dx, dy) / kTankMaxTurn;
  }
  const double speed01 = steer_speed(distance(dx, dy)) / kTankMaxSpeed;
  act[0] = static_cast<float>(2.0 * speed01 - 1.0);
  act[1] = static_cast<float>(turn);
  act[2] = fire ? 1.0f : -1.0f;
}

}  // namespace tp::tank
