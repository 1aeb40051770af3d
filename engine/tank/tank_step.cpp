// One step of the tank game: blue command, red decision, then the reference object pass in list
// order.
#include <algorithm>
#include <cmath>

#include "engine/tank/tank_domain.h"
#include "engine/tank/tank_math.h"

namespace tp::tank {

void TankDomain::step(int begin, int end, const float* act, float* obs, float* reward,
                      uint8_t* terminated, uint8_t* truncated) {
  const size_t dim = static_cast<size_t>(obs_dim_);
  for (int i = begin; i < end; ++i) {
    step_instance(i, act + 3 * static_cast<size_t>(i), reward + i);
    terminated[i] = 0;
    truncated[i] = d_.t[i] == d_.episode_steps[i];
    observation(i, obs + dim * i);
  }
}

void TankDomain::step_instance(int i, const float* act, float* reward) {
  Rng rng;
  rng.key = d_.rng_key[i];
  rng.counter = d_.rng_counter[i];
  ++d_.t[i];
  step_reward_[i] = 0;
  // Steps 2-3 of spec §4.2 use the positions at the end of the previous step.
  command_blue(i, act);
  red_decide(i);
  // The object pass (§4.3): obstacles and bases are static; then blue, red, the flags, bullets.
  tank_turn(i, kBlue, rng);
  tank_turn(i, kRed, rng);
  for (int f = 0; f < 2; ++f) {
    const int carrier = d_.flag_carrier[f][i];
    if (carrier != kNoCarrier) {
      d_.flag_x[f][i] = d_.tank[carrier].x[i];
      d_.flag_y[f][i] = d_.tank[carrier].y[i];
    }
  }
  bullets_turn(i);
  push_frame(i);
  d_.rng_counter[i] = rng.counter;
  *reward = static_cast<float>(opt_.reward_scale * step_reward_[i]);
}

void TankDomain::command_blue(int i, const float* a) {
  TankArrays& B = d_.tank[kBlue];
  const double linear = sanitize_action(a[0]);
  const double angular = sanitize_action(a[1]);
  const double trigger = sanitize_action(a[2]);
  // Written even while dead; they are simply not applied then (§6.2).
  B.speed[i] = (linear + 1.0) / 2.0 * kTankMaxSpeed;
  B.turn[i] = angular * kTankMaxTurn;
  // round((a2 + 1) / 2) == 1 with round-half-even (Q22): fire iff a2 > 0.
  const bool wants_fire = std::nearbyint((trigger + 1.0) / 2.0) == 1.0;
  if (wants_fire && B.reload[i] == 0 && !B.dead[i]) fire(i, kBlue);
}

void TankDomain::fire(int i, int team) {
  TankArrays& T = d_.tank[team];
  const int n = d_.bullet_count[i];
  // Never reached with the reference constants (at most two bullets per tank are in flight); a
  // shot that finds no free slot is not created, and the reload still starts.
  if (n < kMaxBullets) {
    BulletArrays& b = d_.bullet;
    const size_t s = static_cast<size_t>(i) * kMaxBullets + n;
    b.x[s] = b.prev_x[s] = T.x[i] + T.dir_x[i] * kBulletOffset;
    b.y[s] = b.prev_y[s] = T.y[i] + T.dir_y[i] * kBulletOffset;
    b.dir_x[s] = T.dir_x[i];
    b.dir_y[s] = T.dir_y[i];
    b.owner[s] = static_cast<uint8_t>(team);
    b.term[s] = 0;
    d_.bullet_count[i] = n + 1;
  }
  T.reload[i] = 1;
  ++T.shots[i];
}

void TankDomain::sector_block(int i, int team, double px, double py) {
  TankArrays& T = d_.tank[team];
  const double ang = bearing_deg(-(px - T.x[i]), py - T.y[i]);  // atan2(-dx, dy) in [0, 360)
  uint8_t bit;
  if (ang > 135 && ang <= 225) {
    bit = kBlockUp;
  } else if (ang > 225 && ang <= 315) {
    bit = kBlockRight;
  } else if (ang <= 45 || ang > 315) {
    bit = kBlockDown;
  } else {
    bit = kBlockLeft;
  }
  T.block[i] |= bit;
}

void TankDomain::wall_test(int i, int team) {
  TankArrays& T = d_.tank[team];
  // Uses the stored sides, which a respawn does not refresh (Q8).
  if (T.box_y[i] - kTankHalf <= 0) {
    T.block[i] |= kBlockUp;
  } else if (T.box_y[i] + kTankHalf >= model_.arena_h) {
    T.block[i] |= kBlockDown;
  }
  if (T.box_x[i] + kTankHalf >= model_.arena_w) {
    T.block[i] |= kBlockRight;
  } else if (T.box_x[i] - kTankHalf <= 0) {
    T.block[i] |= kBlockLeft;
  }
}

void TankDomain::tank_turn(int i, int team, Rng& rng) {
  TankArrays& T = d_.tank[team];
  const TankArrays& O = d_.tank[1 - team];
  const double x = T.x[i], y = T.y[i], h = T.heading[i];
  // Touch tests against the other objects in list order (§5.2): obstacles, bases, the other
  // tank, flags. Bases come before flags, so a pickup inside the own zone scores a step later.
  for (const Square& ob : model_.obstacles) {
    if (geom_.tank_touches_square(x, y, h, ob.centre.x, ob.centre.y, ob.size)) {
      sector_block(i, team, ob.centre.x, ob.centre.y);
    }
  }
  const int enemy_flag = 1 - team;
  if (T.carrying[i]) {
    const Square& base = model_.base[team];
    if (geom_.tank_touches_square(x, y, h, base.centre.x, base.centre.y, base.size)) {
      ++T.captures[i];
      step_reward_[i] += team == kBlue ? 1 : -1;
      d_.flag_x[enemy_flag][i] = model_.flag_home[enemy_flag].centre.x;
      d_.flag_y[enemy_flag][i] = model_.flag_home[enemy_flag].centre.y;
      d_.flag_carrier[enemy_flag][i] = kNoCarrier;
      T.carrying[i] = 0;
    }
  }
  if (!T.ghost[i] && !O.ghost[i] && geom_.tanks_touch(x, y, h, O.x[i], O.y[i], O.heading[i])) {
    sector_block(i, team, O.x[i], O.y[i]);
  }
  if (geom_.tank_touches_square(x, y, h, d_.flag_x[enemy_flag][i], d_.flag_y[enemy_flag][i],
                                model_.flag_home[enemy_flag].size)) {
    T.carrying[i] = 1;
    if (d_.flag_carrier[enemy_flag][i] == kNoCarrier) {
      d_.flag_carrier[enemy_flag][i] = static_cast<int8_t>(team);
      ++T.pickups[i];
    }
  }
  wall_test(i, team);
  if (T.dead[i]) {
    // Respawn hazard (§8.2): a new U{100..200} every dead step, so the delay has mean 112.3.
    const int draw = static_cast<int>(rng.uniform_int(kRespawnMin, kRespawnMax));
    if (d_.t[i] > T.death_step[i] + draw) {
      T.dead[i] = 0;
      T.x[i] = T.dest_x[i] = model_.spawn[team].x;
      T.y[i] = T.dest_y[i] = model_.spawn[team].y;
      T.dest_blue[i] = 0;
      T.ghost[i] = 1;
      T.ghost_counter[i] = 0;
      if (!opt_.strict_quirks) {
        T.block[i] = 0;
        T.box_x[i] = T.x[i];
        T.box_y[i] = T.y[i];
      }
    }
    return;  // a dead (or just respawned) tank is not updated
  }
  update_tank(i, team);
}

void TankDomain::update_tank(int i, int team) {
  TankArrays& T = d_.tank[team];
  if (team == kRed) {
    if (d_.opponent_on[i]) {
      red_autopilot(i);
    } else {
      T.speed[i] = 0.0;
      T.turn[i] = 0.0;
    }
  }
  if (T.ghost[i]) {
    if (T.ghost_counter[i] > kGhostCount) {
      T.ghost[i] = 0;
      T.ghost_counter[i] = 0;
    } else {
      ++T.ghost_counter[i];
    }
  }
  if (T.reload[i] > 0) ++T.reload[i];
  if (T.reload[i] == kReloadSteps) T.reload[i] = 0;
  const double turn = T.turn[i], speed = T.speed[i];
  if (turn != 0.0) {
    // dir is rotated exactly while the heading is rounded (Q11).
    rotate_like_reference(T.dir_x[i], T.dir_y[i], turn);
    T.heading[i] = round2(py_mod(T.heading[i] + turn, 360.0));
  }
  double vx = T.dir_x[i], vy = T.dir_y[i];
  const uint8_t block = T.block[i];
  if (block & kBlockUp) vy = std::max(vy, 0.0);
  if (block & kBlockRight) vx = std::min(vx, 0.0);
  if (block & kBlockDown) vy = std::min(vy, 0.0);
  if (block & kBlockLeft) vx = std::max(vx, 0.0);
  T.x[i] += vx * speed;
  T.y[i] += vy * speed;
  T.applied_speed[i] = speed;
  T.applied_turn[i] = turn;
  T.block[i] = 0;
  T.box_x[i] = T.x[i];
  T.box_y[i] = T.y[i];
}

void TankDomain::kill(int i, int team) {
  TankArrays& T = d_.tank[team];
  if (T.carrying[i]) {
    // Drop where the carrier stands (its post-move position); no automatic return (Q18).
    const int f = 1 - team;
    d_.flag_carrier[f][i] = kNoCarrier;
    d_.flag_x[f][i] = T.x[i];
    d_.flag_y[f][i] = T.y[i];
    T.carrying[i] = 0;
  }
  TankArrays& R = d_.tank[kRed];
  if (team == kBlue && R.dest_blue[i]) {
    // Red's destination was blue itself: it stays where blue died (the reference's destination
    // is blue's old position vector, which the respawn replaces rather than moves).
    R.dest_x[i] = T.x[i];
    R.dest_y[i] = T.y[i];
    R.dest_blue[i] = 0;
  }
  T.dead[i] = 1;
  T.death_step[i] = d_.t[i];
  T.reload[i] = 0;
  T.x[i] = T.dest_x[i] = kDeadX;
  T.y[i] = T.dest_y[i] = kDeadY;
  T.dest_blue[i] = 0;
  T.box_x[i] = T.x[i];
  T.box_y[i] = T.y[i];
  T.applied_speed[i] = 0.0;
  T.applied_turn[i] = 0.0;
  ++T.deaths[i];
}

void TankDomain::bullets_turn(int i) {
  BulletArrays& b = d_.bullet;
  const size_t base = static_cast<size_t>(i) * kMaxBullets;
  int n = d_.bullet_count[i];
  bool skip = false;
  for (int j = 0; j < n;) {
    if (skip) {  // Q12: the object after a removed one neither tests nor moves this step
      skip = false;
      ++j;
      continue;
    }
    const size_t s = base + j;
    bool term = b.term[s];
    const double px = b.prev_x[s], py = b.prev_y[s], x = b.x[s], y = b.y[s];
    for (const Square& ob : model_.obstacles) {
      if (geom_.bullet_touches(px, py, x, y, ob.centre.x, ob.centre.y, ob.size, 0.0)) term = true;
    }
    for (int team = 0; team < 2; ++team) {
      const TankArrays& T = d_.tank[team];
      if (b.owner[s] == team || T.ghost[i] || T.dead[i]) continue;
      if (geom_.bullet_touches(px, py, x, y, T.x[i], T.y[i], kTankSize, T.heading[i])) {
        term = true;
        kill(i, team);
      }
    }
    if (term) {
      for (int k = j; k + 1 < n; ++k) {
#define TP_SHIFT_BULLET(type, name) b.name[base + k] = b.name[base + k + 1];
        TP_BULLET_FIELDS(TP_SHIFT_BULLET)
#undef TP_SHIFT_BULLET
      }
      --n;
      skip = opt_.strict_quirks;
      continue;
    }
    // Out of the arena: marked now, moved once more, removed after its next touch test (Q13).
    if (x < 0 || x > model_.arena_w || y < 0 || y > model_.arena_h) b.term[s] = 1;
    b.prev_x[s] = x;
    b.prev_y[s] = y;
    b.x[s] = x + b.dir_x[s] * kBulletSpeed;
    b.y[s] = y + b.dir_y[s] * kBulletSpeed;
    ++j;
  }
  d_.bullet_count[i] = n;
}

void TankDomain::pre_roll(int i) {
  // Net effect of the reference's pre-roll pass (§4.1): walls, then one update of each tank. Blue
  // moves 4 px along its heading (clipped at the wall); red, aimed at its own position, stops.
  for (int team = 0; team < 2; ++team) {
    wall_test(i, team);
    update_tank(i, team);
  }
}

}  // namespace tp::tank
