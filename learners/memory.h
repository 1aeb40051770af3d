// Process-wide memory settings that the learners' hot paths depend on.
#pragma once

#include <cstddef>

namespace tp {

// Keeps freed blocks in the heap instead of returning them to the kernel (glibc otherwise unmaps
// every large block on free, and Eigen's GEMM allocates its packing buffers on every call, so
// each product would pay fresh page faults). Sets M_MMAP_THRESHOLD and M_TRIM_THRESHOLD; either
// alone does not help. Idempotent; called by every learner constructor.
void tune_allocator();

// Asks for transparent huge pages on the whole 2 MiB pages inside [p, p + bytes) (a no-op where
// the kernel does not allow it). Large activation buffers are allocated once and reused.
void advise_hugepages(void* p, size_t bytes);

}  // namespace tp
