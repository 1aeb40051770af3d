// Helpers for the tank tests: building situations through snapshots and stepping one instance.
#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "engine/tank/tank_domain.h"

namespace tp::tank::testing {

inline constexpr std::array<float, 3> kIdle = {-1.0f, 0.0f, -1.0f};
inline constexpr std::array<float, 3> kAhead = {1.0f, 0.0f, -1.0f};
inline constexpr std::array<float, 3> kFire = {-1.0f, 0.0f, 1.0f};

inline TankOptions quiet_options() {
  TankOptions o;
  o.opponent = false;  // red idle: most rule tests isolate one mechanism
  return o;
}

inline std::unique_ptr<TankDomain> make_tank(int n = 1, TankOptions o = quiet_options()) {
  return std::make_unique<TankDomain>(n, o);
}

// Places a tank (position, heading, the exact direction vector, fresh box sides).
inline void pose(TankSnapshot::Tank& t, double x, double y, double heading_deg) {
  t.x = x;
  t.y = y;
  t.heading = heading_deg;
  t.dir_x = std::cos(heading_deg * M_PI / 180.0);
  t.dir_y = std::sin(heading_deg * M_PI / 180.0);
  t.box_x = x;
  t.box_y = y;
  t.block = 0;
}

struct StepResult {
  std::vector<float> obs;
  float reward = 0;
  uint8_t terminated = 0, truncated = 0;
};

// Steps instance 0 of a one-instance domain.
inline StepResult step1(TankDomain& d, const std::array<float, 3>& a) {
  StepResult r;
  r.obs.resize(d.spec().observation.dim());
  d.step(0, 1, a.data(), r.obs.data(), &r.reward, &r.terminated, &r.truncated);
  return r;
}

inline StepResult step_n(TankDomain& d, const std::array<float, 3>& a, int n) {
  StepResult r;
  for (int k = 0; k < n; ++k) r = step1(d, a);
  return r;
}

}  // namespace tp::tank::testing
