// The seed of a data-parallel rank's own random streams, derived from the run's seed.
#pragma once

#include <cstdint>

#include "core/rng.h"

namespace tp {

// The seed rank `rank` of a data-parallel run uses in place of the run's `seed` for its own
// streams (environment episodes, rollout noise, control mixing). Rank 0 keeps the seed itself,
// so a run on one rank is exactly a run without MPI; the others' seeds are below 2^53 so they
// pass every option reader of a seed.
inline uint64_t rank_seed(uint64_t seed, int rank) {
  if (rank == 0) return seed;
  return derive_seed(seed, 0x52414E4B, static_cast<uint64_t>(rank)) >> 11;  // "RANK"
}

}  // namespace tp
