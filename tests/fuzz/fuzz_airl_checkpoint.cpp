// Fuzz harness: saved AIRL discriminators (airl:load), then the reward of a rollout.
#include "tests/fuzz/fuzz_lua.h"

namespace {

// One discriminator for the whole process: collecting its demonstrations is the slow part, and
// airl:load reuses them whenever a state names the same ones.
constexpr const char* kSetup = R"(
  env = taskphase.make("pickplace", {n = 2, seed = 6, threads = 1})
  airl = taskphase.airl(env, {demos = 2, hidden = {8}, seed = 6})
  function fuzz_one(input)
    airl:load(input)
  end
)";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tp::fuzz::run_lua_input(kSetup, data, size);
  return 0;
}
