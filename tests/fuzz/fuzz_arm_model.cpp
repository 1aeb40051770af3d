// Fuzz harness: arm model files (parse_arm_model), then a short pick-and-place episode on the
// model.
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include "engine/arm/arm_domain.h"
#include "engine/arm/arm_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tp::arm::ArmModel model;
  try {
    model = tp::arm::parse_arm_model(text, "fuzz.model");
  } catch (const std::exception&) {
    return 0;
  }
  // An accepted model must build a world and step it; a few steps keep the rate useful.
  try {
    tp::arm::ArmDomain d("pickplace", 1, model, tp::arm::ArmOptions{});
    std::vector<float> obs(d.spec().observation.dim());
    std::vector<float> act(d.spec().action.dim());
    float reward;
    uint8_t term, trunc;
    d.reset(0, 1, obs.data());
    for (int t = 0; t < 5; ++t) {
      d.demonstrate(0, 1, act.data());
      d.step(0, 1, act.data(), obs.data(), &reward, &term, &trunc);
    }
  } catch (const std::exception&) {
    // A model the domain refuses (e.g. no room to place the object) is refused with a message.
  }
  return 0;
}
