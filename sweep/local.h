// The local back end of sweeps: task processes on this machine, and one task run in place.
#pragma once

#include <string>

#include "sweep/grid.h"

namespace tp::sweep {

// The path of the running taskphase executable (what tasks and array elements run).
std::string self_executable();

// --local: up to `jobs` task processes at once; returns the exit status of the sweep (0 when every
// task finished, 1 if any failed, 130 if interrupted).
int run_local(const Sweep& s, int jobs);

// --task K: prepares task K and replaces this process with its `taskphase run`.
int exec_task(const Sweep& s, int index);

}  // namespace tp::sweep
