// A saved AIRL learner: where its demonstrations came from, then the discriminator's own state,
// so a load re-collects the very same demonstrations (the demonstrator and the env seeds are
// deterministic) instead of storing them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tp {

// How the demonstrations were collected: `demos` episodes' worth, `transitions` in all over
// `envs` instances of a second batch of the env's domain, seeded by `seed`; or, when `file` is
// not empty, read from that .npz (learners/demonstrations.h): then `demos` counts its
// trajectories, `transitions` its steps, and `envs` is 1 and `seed` 0.
struct DemoSource {
  int demos = 50;
  int envs = 50;
  int64_t transitions = 0;
  uint64_t seed = 0;
  std::string file;
  bool operator==(const DemoSource&) const = default;
};

struct AirlState {
  std::string env_name;  // the domain the demonstrations come from
  DemoSource demo;
  std::vector<uint8_t> inner;  // Airl::save()
};

// Sealed bytes (core/sealed.h) of the header "taskphase-airl-lua-2", the env name, the source
// (its file name last, empty for collected demonstrations) and the inner state; states of header
// "taskphase-airl-lua-1" (before demonstration files: no file name) still read.
std::vector<uint8_t> write_airl_state(const AirlState& s);
// Reads and checks them: the source in the ranges taskphase.airl accepts (a damaged state must
// not order billions of demonstrations before anything else is checked), and the discriminator's
// recorded training-set size equal to the collection the source orders. Throws
// std::runtime_error naming what is wrong.
AirlState read_airl_state(const void* data, size_t size);

}  // namespace tp
