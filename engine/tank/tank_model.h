// The constant part of the tank game: rule constants of the reference and the map (arena,
// obstacles, bases, spawns).
#pragma once

#include <string>
#include <vector>

namespace tp::tank {

// Rule constants of the reference game (spec tank.md §2.2). Lengths in px, times in steps.
inline constexpr double kTankSize = 50.0;
inline constexpr double kTankHalf = 25.0;
inline constexpr double kTankMaxSpeed = 4.0;
inline constexpr double kTankMaxTurn = 7.0;
inline constexpr double kBulletSize = 6.0;
inline constexpr double kBulletSpeed = 10.0;
inline constexpr double kTouchMargin = 10.0;
inline constexpr int kReloadSteps = 100;  // counter wrap value; effective fire interval 99 steps
inline constexpr int kGhostCount = 5;
inline constexpr int kRespawnMin = 100;
inline constexpr int kRespawnMax = 200;
inline constexpr double kSightRange = 600.0;
inline constexpr double kFireRange = 300.0;
// 25 / cos(45 rad): the original meant 25*sqrt(2) but passed radians (quirk Q4).
inline constexpr double kRAuto = 47.589860185110616;
// kRAuto + 3 / cos(45 rad): distance ahead of the shooter's centre where a bullet appears.
inline constexpr double kBulletOffset = 53.30064340732389;
inline constexpr double kDeadX = -50.0;
inline constexpr double kDeadY = -50.0;
inline constexpr int kDefaultEpisodeSteps = 20480;
// Fixed bullet slots per instance: a 99-step reload and at most ~115 steps of flight allow two
// bullets per tank in flight (Q14); two spare slots absorb the one-step removal delays of Q12/Q13.
inline constexpr int kMaxBullets = 6;
inline constexpr int kMaxObstacles = 16;

struct Point {
  double x = 0.0, y = 0.0;
};

struct Square {
  Point centre;
  double size = 0.0;
};

// Team indices used everywhere: 0 = blue (the agent), 1 = red (the rule-based opponent).
inline constexpr int kBlue = 0;
inline constexpr int kRed = 1;

struct TankModel {
  double arena_w = 800.0, arena_h = 800.0;
  std::vector<Square> obstacles;  // observation order
  Square base[2];                 // capture zones, by team
  Square flag_home[2];            // flag squares at home, by team (flag of team k)
  Point spawn[2];

  // Observation frame length: 10 tank features + 3 per flag, base and obstacle.
  int frame_size() const { return 10 + 3 * (4 + static_cast<int>(obstacles.size())); }
};

// Parses the map text format (see data/maps/blocks_1v1.map and docs/tank.md). Throws
// std::runtime_error naming the line for malformed input or missing objects.
TankModel parse_map(const std::string& text, const std::string& origin);
// The 1v1 "blocks" map, embedded in the binary at build time from data/maps/blocks_1v1.map.
const std::string& default_map_text();
// Reads and parses a map file.
TankModel load_map_file(const std::string& path);

}  // namespace tp::tank
