// Counter-based random streams: value k of stream (seed, a, b) is a pure function of its inputs.
#pragma once

#include <cmath>
#include <cstdint>

namespace tp {

// Strong 64-bit finaliser (the splitmix64 output function); bijective, so distinct counters never
// collide within a stream.
inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Derives a child seed from a parent seed and up to two indices (instance, episode, purpose...).
// Used so that instance i's randomness depends only on (seed, i) and never on N, threads or order.
inline uint64_t derive_seed(uint64_t seed, uint64_t a, uint64_t b = 0) {
  uint64_t k = mix64(seed + 0x9E3779B97F4A7C15ULL);
  k = mix64(k ^ (a * 0xD1B54A32D192ED03ULL + 0x8CB92BA72F3D8DD7ULL));
  k = mix64(k ^ (b * 0xABC98388FB8FAC03ULL + 0x2545F4914F6CDD1DULL));
  return k;
}

// A stream is (key, counter); drawing increments the counter. Copying a Rng forks the stream, and
// the 16-byte state makes it cheap to store per instance in struct-of-arrays data or checkpoints.
struct Rng {
  uint64_t key = 0;
  uint64_t counter = 0;

  Rng() = default;
  explicit Rng(uint64_t seed) : key(mix64(seed ^ 0x6A09E667F3BCC909ULL)) {}
  static Rng stream(uint64_t seed, uint64_t a, uint64_t b = 0) {
    return Rng(derive_seed(seed, a, b));
  }

  uint64_t next_u64() {
    // Two rounds of mixing over (key, counter) so consecutive counters are unrelated.
    return mix64(mix64(key + 0x9E3779B97F4A7C15ULL * ++counter) ^ key);
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in [0, 1) with 24 random bits (exactly representable as float).
  float uniformf() { return static_cast<float>(next_u64() >> 40) * 0x1.0p-24f; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [lo, hi] inclusive, without modulo bias (Lemire's method, rejection-free
  // in practice for small ranges).
  int64_t uniform_int(int64_t lo, int64_t hi) {
    const uint64_t range = static_cast<uint64_t>(hi - lo) + 1;
    if (range == 0) return static_cast<int64_t>(next_u64());
    for (;;) {
      const unsigned __int128 m = static_cast<unsigned __int128>(next_u64()) * range;
      const uint64_t low = static_cast<uint64_t>(m);
      if (low >= (0 - range) % range) return lo + static_cast<int64_t>(m >> 64);
    }
  }
  // Standard normal by Box-Muller; uses exactly two draws per call so the stream position is
  // predictable (no cached second value to save in snapshots).
  double normal() {
    double u1 = uniform();
    const double u2 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
};

}  // namespace tp
