// Fuzz harness: PPO agent checkpoints (taskphase.load), then acting and one training iteration.
#include "tests/fuzz/fuzz_lua.h"

namespace {

// The env of tests/golden/agent_v1.ckpt, so that file and its mutations reach the deep checks.
constexpr const char* kSetup = R"(
  env = taskphase.make("tank", {n = 4, seed = 6, threads = 1, episode_steps = 64})
  function fuzz_one(input)
    env:reset()
    local agent = taskphase.load(input, env)
    agent:act(env:observation())
    agent:iterate{steps = 4 * 8}
  end
)";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tp::fuzz::run_lua_input(kSetup, data, size);
  return 0;
}
