// The changing part of N tank games in struct-of-arrays form, and the one-instance snapshot it
// converts to.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/tank/tank_model.h"

namespace tp::tank {

// Block flag bits (spec §5.3): the direction in which the tank may not move this update.
inline constexpr uint8_t kBlockUp = 1, kBlockRight = 2, kBlockDown = 4, kBlockLeft = 8;
inline constexpr int8_t kNoCarrier = -1;
// Longest frame the fixed-size snapshot can hold (kMaxObstacles, plus the velocity extension).
inline constexpr int kMaxFrame = 10 + 3 * (4 + kMaxObstacles) + 2;
inline constexpr int kStack = 4;

// Per-tank fields, listed once so the arrays and the snapshot cannot drift apart.
//   dir_*: unit motion direction, rotated exactly (Q11); heading: rounded to 0.01 degrees.
//   box_x/box_y: centre of the box whose sides (box -+ 25) the wall test uses: the position at the
//   last update or death, so stale after a respawn (Q8).
//   applied_*: speed and turn used in the tank's most recent update (velocity extension, §10.4).
//   dest_*: red's autopilot destination; dest_blue: "destination = the blue tank" (live, Q9).
#define TP_TANK_FIELDS(X)                                                                       \
  X(double, x)                                                                                  \
  X(double, y)                                                                                  \
  X(double, heading)                                                                            \
  X(double, dir_x) X(double, dir_y) X(double, speed) X(double, turn) X(double, box_x)           \
      X(double, box_y) X(double, applied_speed) X(double, applied_turn) X(double, dest_x)       \
          X(double, dest_y) X(int32_t, reload) X(int32_t, ghost_counter) X(int32_t, death_step) \
              X(int32_t, captures) X(int32_t, deaths) X(int32_t, pickups) X(int32_t, shots)     \
                  X(uint8_t, dead) X(uint8_t, ghost) X(uint8_t, block) X(uint8_t, carrying)     \
                      X(uint8_t, dest_blue)

// Per-bullet-slot fields; slots 0..count-1 are alive, in creation order (the reference list order).
//   prev_*: position at the previous touch test (the start of the swept segment).
//   term: marked for removal after one more touch test (bullet left the arena, Q13).
#define TP_BULLET_FIELDS(X) \
  X(double, x)              \
  X(double, y)              \
  X(double, dir_x)          \
  X(double, dir_y) X(double, prev_x) X(double, prev_y) X(uint8_t, owner) X(uint8_t, term)

// Per-instance scalars other than tanks, flags and bullets.
//   t: steps taken in this episode; rng_*: the instance's random stream; episode_steps,
//   opponent_on, opponent_fire: runtime parameters a curriculum may change.
#define TP_INSTANCE_FIELDS(X)                                                \
  X(int32_t, t)                                                              \
  X(int32_t, bullet_count)                                                   \
  X(uint64_t, rng_key)                                                       \
  X(uint64_t, rng_counter) X(int32_t, episode_steps) X(uint8_t, opponent_on) \
      X(uint8_t, opponent_fire)

#define TP_DECLARE_ARRAY(type, name) std::vector<type> name;
#define TP_DECLARE_VALUE(type, name) type name{};

struct TankArrays {
  TP_TANK_FIELDS(TP_DECLARE_ARRAY)
};
struct BulletArrays {  // [N x kMaxBullets], slot j of instance i at i * kMaxBullets + j
  TP_BULLET_FIELDS(TP_DECLARE_ARRAY)
};

struct TankData {
  TankArrays tank[2];  // by team
  // Flag of team k: position and carrier team (kNoCarrier when on the ground).
  std::vector<double> flag_x[2], flag_y[2];
  std::vector<int8_t> flag_carrier[2];
  BulletArrays bullet;
  TP_INSTANCE_FIELDS(TP_DECLARE_ARRAY)
  // Frame-stack ring: [N x kStack x frame], frame_head[i] is the slot of the newest frame.
  std::vector<float> frames;
  std::vector<uint8_t> frame_head;

  void allocate(int n, int frame);
};

// One instance, as plain values (for get_state/set_state, tests and the renderer).
struct TankSnapshot {
  struct Tank {
    TP_TANK_FIELDS(TP_DECLARE_VALUE)
  } tank[2];
  struct Flag {
    double x = 0.0, y = 0.0;
    int8_t carrier = kNoCarrier;
  } flag[2];
  struct Bullet {
    TP_BULLET_FIELDS(TP_DECLARE_VALUE)
  } bullet[kMaxBullets];
  TP_INSTANCE_FIELDS(TP_DECLARE_VALUE)
  // Stacked frames oldest first (kStack x frame values used).
  float frames[kStack * kMaxFrame] = {};
};

}  // namespace tp::tank
