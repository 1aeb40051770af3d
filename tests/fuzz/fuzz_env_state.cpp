// Fuzz harness: env:load_state snapshots of the tank and pick-and-place batches, then a few steps.
#include "tests/fuzz/fuzz_lua.h"

namespace {

// The first byte picks the domain, so one corpus covers both snapshot formats.
constexpr const char* kSetup = R"(
  envs = {
    taskphase.make("tank", {n = 4, seed = 6, threads = 1, episode_steps = 64}),
    taskphase.make("pickplace", {n = 2, seed = 6, threads = 1}),
  }
  function fuzz_one(input)
    local env = envs[(input:byte(1) or 0) % 2 + 1]
    env:reset()
    env:load_state(input:sub(2))
    for _ = 1, 3 do env:step(env:demonstrator()) end
  end
)";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tp::fuzz::run_lua_input(kSetup, data, size);
  return 0;
}
