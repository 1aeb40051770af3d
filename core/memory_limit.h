// How much memory one buffer may take before it is refused with a clear error, not the OOM killer.
#pragma once

#include <cstdint>
#include <string>

namespace tp {

// The smallest of: physical memory, the address-space limit (ulimit -v) and TASKPHASE_MEMORY_MB
// when set (e.g. a Slurm job's --mem, or a fuzz harness's rss limit). Read once per process.
int64_t memory_limit_bytes();

// Throws std::length_error naming `what`, the bytes it needs and the limit (and where the limit
// came from) when `bytes` is above memory_limit_bytes(). Buffers sized from options or from saved
// files call it before they allocate, so a size that cannot fit is an error, never a crash.
void check_memory(double bytes, const std::string& what);

}  // namespace tp
