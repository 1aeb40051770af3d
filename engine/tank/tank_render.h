// Pictures of one tank game with Cairo: arena, bases, flags, tanks with headings, bullets and
// trails.
#pragma once

#include <deque>
#include <string>

#include "engine/tank/tank_data.h"
#include "engine/tank/tank_model.h"

namespace tp::tank {

class TankPainter {
 public:
  // trail_steps: how many recent positions of each tank the trails show.
  explicit TankPainter(const TankModel& model, int trail_steps = 150);

  // Adds the tanks' current positions to the trails (call once per step).
  void record(const TankSnapshot& s);
  void clear_trails();
  // Draws the state under a title line and a score line and writes a PNG; throws
  // std::runtime_error on failure.
  void write_png(const TankSnapshot& s, const std::string& caption, const std::string& path) const;

  int width() const;
  int height() const;

 private:
  struct TrailPoint {
    double x, y;
    bool alive;
  };
  const TankModel& model_;
  int trail_steps_;
  std::deque<TrailPoint> trail_[2];
};

}  // namespace tp::tank
