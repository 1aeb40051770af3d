// Reward mixer: constant or random phasing of a dense reward into the target reward.
#include "batch/reward_mixer.h"

#include <stdexcept>

#include "core/bytes.h"
#include "core/config.h"

namespace tp {

RewardMixer::RewardMixer(int n, uint64_t seed, std::string variant)
    : n_(n), variant_(std::move(variant)), rng_(n) {
  if (variant_ != "constant" && variant_ != "random") {
    throw ConfigError("config key 'reward_mixer' = '" + variant_ +
                      "' is not allowed; choose one of constant | random");
  }
  for (int i = 0; i < n; ++i) rng_[i] = Rng::stream(seed, static_cast<uint64_t>(i), 0x524D);
}

void RewardMixer::mix(int T, double beta, const float* dense, const float* target, float* out) {
  if (!(beta >= 0.0 && beta <= 1.0)) {
    throw ConfigError("config key 'beta' = " + std::to_string(beta) +
                      " is out of range; allowed [0, 1]");
  }
  const size_t total = static_cast<size_t>(T) * n_;
  if (variant_ == "constant") {
    const float w = static_cast<float>(1.0 - beta);
    for (size_t k = 0; k < total; ++k) out[k] = w * dense[k] + target[k];
    return;
  }
  // Draws run per instance along time so instance i's draws never depend on N.
  for (int t = 0; t < T; ++t) {
    for (int i = 0; i < n_; ++i) {
      const size_t k = static_cast<size_t>(t) * n_ + i;
      const bool with_dense = rng_[i].uniform() > beta;
      out[k] = with_dense ? dense[k] + target[k] : target[k];
    }
  }
}

std::vector<uint8_t> RewardMixer::save_state() const {
  ByteWriter w;
  w.put_vector(rng_);
  return w.take();
}

void RewardMixer::load_state(const std::vector<uint8_t>& bytes) {
  ByteReader r(bytes, "reward mixer state");
  auto v = r.get_vector<Rng>();
  r.expect_done();
  if (static_cast<int>(v.size()) != n_) throw std::runtime_error("reward mixer state: wrong size");
  rng_ = std::move(v);
}

}  // namespace tp
