// The reward mixer of reward phasing: combines a dense reward R_d with the target reward R_f.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/rng.h"

namespace tp {

// Variants (paper §3.2; phasing.md §3.3):
//   constant V1: R = (1 - beta) * R_d + R_f
//   random   V2: R = R_d + R_f with probability (1 - beta) (a U[0,1) draw > beta), else R_f
class RewardMixer {
 public:
  RewardMixer(int n, uint64_t seed, std::string variant);

  // dense, target, out: [T x N] in rollout order; out may alias target.
  void mix(int T, double beta, const float* dense, const float* target, float* out);

  const std::string& variant() const { return variant_; }
  std::vector<uint8_t> save_state() const;
  void load_state(const std::vector<uint8_t>& bytes);

 private:
  int n_;
  std::string variant_;
  std::vector<Rng> rng_;
};

}  // namespace tp
