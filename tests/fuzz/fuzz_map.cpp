// Fuzz harness: tank map files (parse_map), then a game on the parsed map.
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include "engine/tank/tank_domain.h"
#include "engine/tank/tank_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tp::tank::TankModel model;
  try {
    model = tp::tank::parse_map(text, "fuzz.map");
  } catch (const std::exception&) {
    return 0;  // refused with a message: the expected outcome for most inputs
  }
  // A map the parser accepts must give a game that runs: the parser is the only gate.
  tp::tank::TankOptions options;
  options.episode_steps = 64;
  tp::tank::TankDomain d(1, options, model);
  std::vector<float> obs(d.spec().observation.dim());
  float act[3], reward;
  uint8_t term, trunc;
  d.reset(0, 1, obs.data());
  for (int t = 0; t < 64; ++t) {
    d.demonstrate(0, 1, act);
    d.step(0, 1, act, obs.data(), &reward, &term, &trunc);
  }
  return 0;
}
